"""Logs over MAVLink (LOG_*) and MAVLink FTP of the fake vehicle, with pymavlink, against PX4's rules
(sitl/logserver.py, sitl/ftp.py): the downloaded bytes are the ULog files on disk."""

from __future__ import annotations

import struct
import time

import pytest
from pymavlink.dialects.v20 import common as M

from sitl.core import VehicleCore
from sitl.ftp import ERR, MAX_DATA, OP, pack_payload, unpack_payload


class Gcs:
    def __init__(self, core):
        self.core = core
        self.mav = M.MAVLink(None, srcSystem=255, srcComponent=190)
        self.dec = M.MAVLink(None)
        self.seq = 0

    def send(self, msg, pump=False):
        self.core.outbox.clear()
        self.core.handle(self.dec.decode(bytearray(msg.pack(self.mav))), "onboard")
        out = [m for m, _ in self.core.outbox]
        while pump:
            self.core.outbox.clear()
            self.core.service()
            if not self.core.outbox:
                break
            out += [m for m, _ in self.core.outbox]
        return out

    def ftp(self, opcode, data=b"", session=0, offset=0, size=None, pump=False, seq=None):
        self.seq = self.seq + 2 if seq is None else seq
        payload = pack_payload(self.seq, session, opcode, data, offset=offset, size=size)
        out = self.send(self.mav.file_transfer_protocol_encode(0, 1, 1, payload), pump=pump)
        return [unpack_payload(m.payload) for m in out if m.get_type() == "FILE_TRANSFER_PROTOCOL"]


@pytest.fixture
def flown(tmp_path):
    """A core with two finished flights (armed, auto-disarmed on the ground): two ULogs."""
    core = VehicleCore(log_dir=tmp_path)
    core.set_param("COM_DISARM_PRFLT", 1.0)
    g = Gcs(core)
    for _ in range(2):
        g.send(g.mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
        assert core.armed
        core.advance(1100)
        assert not core.armed
        core.advance(2000)  # past the 3 s in which the same arm command counts as a resent copy
    assert len(core.log_paths) == 2
    return core, g


def test_log_list_and_download_equal_the_files(flown):
    core, g = flown
    out = g.send(g.mav.log_request_list_encode(1, 1, 0, 0xFFFF))
    entries = [m for m in out if m.get_type() == "LOG_ENTRY"]
    assert [e.id for e in entries] == [0, 1]
    assert {(e.num_logs, e.last_log_num) for e in entries} == {(2, 2)}  # last_log_num as PX4 fills it
    assert [e.size for e in entries] == [p.stat().st_size for p in core.log_paths]
    for lid, path in enumerate(core.log_paths):
        size = path.stat().st_size
        out = g.send(g.mav.log_request_data_encode(1, 1, lid, 0, 0xFFFFFFFF), pump=True)
        data = [m for m in out if m.get_type() == "LOG_DATA"]
        assert all(m.id == lid for m in data) and len(data) == -(-size // 90)
        got = b"".join(bytes(m.data[:m.count]) for m in sorted(data, key=lambda m: m.ofs))
        assert got == path.read_bytes()
    # a part: 1000 bytes from offset 123
    out = g.send(g.mav.log_request_data_encode(1, 1, 1, 123, 1000), pump=True)
    part = b"".join(bytes(m.data[:m.count]) for m in out if m.get_type() == "LOG_DATA")
    assert part == core.log_paths[1].read_bytes()[123:1123]
    # as PX4: past the end, or an unknown id, gets no answer
    assert g.send(g.mav.log_request_data_encode(1, 1, 1, 10**8, 90), pump=True) == []
    assert g.send(g.mav.log_request_data_encode(1, 1, 7, 0, 90), pump=True) == []
    # erase: the files are gone, a new list has nothing
    g.send(g.mav.log_erase_encode(1, 1))
    assert not any(p.exists() for p in core.log_paths)
    assert [m for m in g.send(g.mav.log_request_list_encode(1, 1, 0, 0xFFFF)) if m.get_type() == "LOG_ENTRY"] == []


def test_ftp_list_open_read_burst(flown):
    core, g = flown
    (r,) = g.ftp(OP["ListDirectory"], b"/")
    assert (r[2], r[4], r[7].split(b"\0")[0]) == (OP["Ack"], OP["ListDirectory"], b"Dlog")
    (r,) = g.ftp(OP["ListDirectory"], b"/log")
    names = [e for e in r[7].split(b"\0") if e]
    assert names == [f"F{p.name}\t{p.stat().st_size}".encode() for p in core.log_paths]
    (r,) = g.ftp(OP["ListDirectory"], b"/log", offset=2)
    assert (r[2], r[7][0]) == (OP["Nak"], ERR["EOF"])
    path = core.log_paths[0]
    want = path.read_bytes()
    (r,) = g.ftp(OP["OpenFileRO"], f"/log/{path.name}".encode())
    assert r[2] == OP["Ack"] and struct.unpack("<I", r[7][:4])[0] == len(want)
    # PX4 has one session: a second open is refused
    (r2,) = g.ftp(OP["OpenFileRO"], f"/log/{path.name}".encode())
    assert (r2[2], r2[7][0]) == (OP["Nak"], ERR["NoSessionsAvailable"])
    got = b""
    while True:
        (r,) = g.ftp(OP["ReadFile"], offset=len(got), size=MAX_DATA)
        if r[2] == OP["Nak"]:
            assert r[7][0] == ERR["EOF"]
            break
        got += r[7]
    assert got == want
    # burst: 239-byte packets, burst_complete once more than 35000 bytes went (147 packets), re-asked
    # from there; the last burst ends with a NAK EOF
    got, sizes = b"", []
    while True:
        packets = g.ftp(OP["BurstReadFile"], offset=len(got), pump=True)
        sizes.append(len(packets))
        for _seq, _s, op, _n, req, complete, off, data in packets[:-1]:
            assert (op, req, complete, off) == (OP["Ack"], OP["BurstReadFile"], 0, len(got))
            assert len(data) == MAX_DATA or off + len(data) == len(want)  # only the file's last packet is short
            got += data
        _seq, _s, op, _n, req, complete, off, data = packets[-1]
        if op == OP["Nak"]:
            assert data[0] == ERR["EOF"]
            break
        assert complete == 1 and off == len(got)
        got += data
    per_burst = -(-35001 // MAX_DATA)
    assert got == want and sizes[:-1] == [per_burst] * (len(want) // (per_burst * MAX_DATA))
    (r,) = g.ftp(OP["TerminateSession"])
    assert r[2] == OP["Ack"]


def test_ftp_refusals_as_px4(flown):
    core, g = flown
    # the parameter file MAVProxy and QGC ask for: this PX4 has none, and says so at once
    (r,) = g.ftp(OP["OpenFileRO"], b"@PARAM/param.pck?withdefaults=1")
    assert (r[2], r[4], r[7][0]) == (OP["Nak"], OP["OpenFileRO"], ERR["FileNotFound"])
    (r,) = g.ftp(OP["ListDirectory"], b"/fs/microsd")
    assert (r[2], r[7][0]) == (OP["Nak"], ERR["FileNotFound"])
    (r,) = g.ftp(OP["ReadFile"], offset=0, size=10)
    assert (r[2], r[7][0]) == (OP["Nak"], ERR["InvalidSession"])
    (r,) = g.ftp(OP["CreateFile"], b"/log/x.txt")
    assert (r[2], r[7][0]) == (OP["Nak"], ERR["FailFileProtected"])
    (r,) = g.ftp(99)
    assert (r[2], r[7][0]) == (OP["Nak"], ERR["UnknownCommand"])
    # the same request again (our reply was lost): the same reply, not a new one
    (a,) = g.ftp(OP["OpenFileRO"], b"/nothing", seq=40)
    (b,) = g.ftp(OP["OpenFileRO"], b"/nothing", seq=40)
    assert a == b and a[0] == 41


def test_mavproxy_style_param_fetch_over_udp(vehicle_factory, udp_port):
    """MAVProxy's parameter fetch over loopback UDP: FTP @PARAM/param.pck first, then, on the NAK,
    PARAM_REQUEST_LIST; the NAK comes at once (no FTP timeout) and every parameter arrives."""
    from pymavlink import mavutil

    fv = vehicle_factory(urls=[f"udpout://127.0.0.1:{udp_port}"], speed=1.0)
    n_params = len(fv.core.params)
    m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{udp_port}", source_system=255, source_component=190)
    try:
        assert m.wait_heartbeat(timeout=10) is not None
        t0 = time.monotonic()
        m.mav.file_transfer_protocol_send(0, 1, 1, pack_payload(0, 0, OP["OpenFileRO"],
                                                                b"@PARAM/param.pck?withdefaults=1\0"))
        nak = m.recv_match(type="FILE_TRANSFER_PROTOCOL", blocking=True, timeout=2)
        assert nak is not None and time.monotonic() - t0 < 1.0
        assert unpack_payload(nak.payload)[2] == OP["Nak"] and unpack_payload(nak.payload)[7][0] == ERR["FileNotFound"]
        m.mav.param_request_list_send(1, 1)
        got = {}
        end = time.monotonic() + 10
        while len(got) < n_params and time.monotonic() < end:
            pv = m.recv_match(type="PARAM_VALUE", blocking=True, timeout=1)
            if pv is not None:
                got[pv.param_id] = pv
        assert len(got) == n_params and {p.param_count for p in got.values()} == {n_params}
        assert got["NAV_RCL_ACT"].param_type == M.MAV_PARAM_TYPE_INT32
        gps = m.recv_match(type="GPS_RAW_INT", blocking=True, timeout=3, condition="GPS_RAW_INT.fix_type==3")
        assert (gps.fix_type, gps.satellites_visible, gps.eph, gps.epv) == (3, 10, 70, 110)
    finally:
        m.close()
