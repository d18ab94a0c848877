import pytest

from px4_smc.link import Endpoint, parse_url

GOOD = [
    ("udpin://127.0.0.1:14540", Endpoint("udpin", "127.0.0.1", 14540)),
    ("udpin://:14540", Endpoint("udpin", "127.0.0.1", 14540)),  # loopback by default
    ("udpin://0.0.0.0:0", Endpoint("udpin", "0.0.0.0", 0)),
    ("UDPIN://localhost:14540", Endpoint("udpin", "localhost", 14540)),
    ("udpin://[::1]:14540", Endpoint("udpin", "::1", 14540)),
    ("udpout://127.0.0.1:14580", Endpoint("udpout", "127.0.0.1", 14580)),
    ("udpout://px4-sitl:14580", Endpoint("udpout", "px4-sitl", 14580)),
    ("udpout://127.0.0.1:14580?bind=:14600", Endpoint("udpout", "127.0.0.1", 14580, bind_port=14600)),
    (
        "udpout://[::1]:14580?bind=[::1]:0",
        Endpoint("udpout", "::1", 14580, bind_host="::1", bind_port=0),
    ),
    ("tcpout://10.0.0.2:5760", Endpoint("tcpout", "10.0.0.2", 5760)),
    ("tcpin://:5760", Endpoint("tcpin", "127.0.0.1", 5760)),
    ("tcp://127.0.0.1", Endpoint("tcpout", "127.0.0.1", 5760)),
    ("serial:///dev/ttyUSB0:921600", Endpoint("serial", device="/dev/ttyUSB0", baud=921600)),
    ("serial:///dev/ttyACM0", Endpoint("serial", device="/dev/ttyACM0", baud=57600)),
    ("serial:///dev/serial/by-id/usb-PX4_FMU:57600", Endpoint("serial", device="/dev/serial/by-id/usb-PX4_FMU", baud=57600)),
    # MAVSDK's older form: all interfaces, port 14540 by default
    ("udp://:14540", Endpoint("udpin", "0.0.0.0", 14540)),
    ("udp://", Endpoint("udpin", "0.0.0.0", 14540)),
    ("udp://127.0.0.1:14550", Endpoint("udpin", "127.0.0.1", 14550)),
]


@pytest.mark.parametrize(("url", "expected"), GOOD)
def test_parse_good(url, expected):
    ep = parse_url(url)
    assert ep == expected
    assert parse_url(ep.url) == ep  # canonical form round-trips


BAD = [
    "",
    "14540",
    "127.0.0.1:14540",
    "ftp://127.0.0.1:21",
    "udpin://",
    "udpin://127.0.0.1",
    "udpin://127.0.0.1:",
    "udpin://127.0.0.1:abc",
    "udpin://127.0.0.1:70000",
    "udpin://127.0.0.1:-1",
    "udpin://::1:14540",
    "udpin://[::1:14540",
    "udpin://[nothost]:14540",
    "udpin://a b:14540",
    "udpin://127.0.0.1:14540?bind=:1",
    "udpout://:14540",
    "udpout://127.0.0.1:0",
    "udpout://127.0.0.1:14540?foo=1",
    "udpout://127.0.0.1:14540?bind=:x",
    "tcpout://127.0.0.1",
    "serial://",
    "serial:///dev/ttyUSB0:fast",
    "serial:///dev/ttyUSB0:0",
    None,
    14540,
]


@pytest.mark.parametrize("url", BAD)
def test_parse_bad(url):
    with pytest.raises(ValueError) as info:
        parse_url(url)
    text = str(info.value)
    assert "\n" not in text
    assert repr(url) in text
