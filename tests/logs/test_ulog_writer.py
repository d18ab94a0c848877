"""ULogWriter: format details checked against pyulog, API errors, flushing."""

from __future__ import annotations

import os
import struct
import time

import numpy as np
import pytest
from pyulog import ULog

from px4_smc.logs import PX4_TOPIC_SCHEMAS, ULogWriter, load_flight

LPOS = [("timestamp", "uint64_t"), ("x", "float"), ("y", "float"), ("z", "float")]


def messages(path):
    """(type, payload) of every message after the 16-byte header."""
    raw = open(path, "rb").read()
    out, off = [], 16
    while off < len(raw):
        size, typ = struct.unpack_from("<HB", raw, off)
        out.append((chr(typ), raw[off + 3 : off + 3 + size]))
        off += 3 + size
    assert off == len(raw), "file does not end on a message boundary"
    return raw[:16], out


def test_file_layout(tmp_path):
    p = tmp_path / "layout.ulg"
    with ULogWriter(p, start_timestamp_us=123_456) as w:
        w.add_info("sys_name", "px4-smc")
        w.add_parameter("MC_ROLL_P", 6.5)
        w.add_topic("vehicle_local_position", LPOS)
        w.write("vehicle_local_position", 0, 200_000, x=1.0, y=2.0, z=3.0)
        w.log("INFO", "hello", 200_000)
    header, msgs = messages(p)
    assert header[:7] == b"ULog\x01\x12\x35"
    assert header[7] == 1
    assert struct.unpack("<Q", header[8:])[0] == 123_456
    types = [t for t, _ in msgs]
    assert types[0] == "B" and len(msgs[0][1]) == 40
    # definitions first (F, I, P), then the data section (A, D, L, S)
    assert types[:4] == ["B", "F", "I", "P"]
    assert types[4] == "A"
    assert "D" in types and "L" in types and types[-1] == "S"
    fmt = msgs[1][1].decode()
    assert fmt == "vehicle_local_position:uint64_t timestamp;float x;float y;float z;"
    d = next(p for t, p in msgs if t == "D")
    msg_id, ts, x, y, z = struct.unpack("<HQfff", d)
    assert (msg_id, ts, x, y, z) == (0, 200_000, 1.0, 2.0, 3.0)


def test_types_and_arrays_roundtrip_pyulog(tmp_path):
    p = tmp_path / "types.ulg"
    schema = [
        ("u64", "uint64_t"), ("i64", "int64_t"), ("u32", "uint32_t"), ("i32", "int32_t"),
        ("u16", "uint16_t"), ("i16", "int16_t"), ("u8", "uint8_t"), ("i8", "int8_t"),
        ("b", "bool"), ("f", "float"), ("d", "double"), ("q", "float[4]"), ("v", "double[2]"),
        ("flags", "uint8_t[3]"), ("name", "char[6]"),
    ]
    rows = []
    with ULogWriter(p) as w:
        t = w.add_topic("all_types", schema)
        for k in range(20):
            row = dict(
                u64=2**64 - 1 - k, i64=-(2**63) + k, u32=2**32 - 1 - k, i32=-(2**31) + k,
                u16=65535 - k, i16=-32768 + k, u8=255 - k, i8=-128 + k, b=bool(k % 2),
                f=k / 3, d=k / 7, q=(k, -k, 0.5, 1 / (k + 1)), v=(np.pi * k, -np.e), flags=(k, 2 * k, 3),
                name="abc",
            )
            rows.append(row)
            t.write(1000 * k, **row)
    u = ULog(str(p))
    assert not u.file_corruption
    d = u.get_dataset("all_types").data
    for k, row in enumerate(rows):
        assert d["timestamp"][k] == 1000 * k
        for key in ("u64", "i64", "u32", "i32", "u16", "i16", "u8", "i8"):
            assert int(d[key][k]) == row[key]
        assert bool(d["b"][k]) == row["b"]
        assert d["f"][k] == np.float32(row["f"])
        assert d["d"][k] == row["d"]
        for i in range(4):
            assert d[f"q[{i}]"][k] == np.float32(row["q"][i])
        assert [d[f"v[{i}]"][k] for i in range(2)] == list(row["v"])
        assert [int(d[f"flags[{i}]"][k]) for i in range(3)] == list(row["flags"])
        assert bytes(int(d[f"name[{i}]"][k]) for i in range(3)) == b"abc"


def test_sequence_forms_are_equivalent(tmp_path):
    schema = [("x", "float"), ("q", "float[4]"), ("ok", "bool")]
    blobs = []
    for form in range(4):
        p = tmp_path / f"form{form}.ulg"
        with ULogWriter(p) as w:
            t = w.add_topic("s", schema)
            if form == 0:
                w.write("s", 0, 10, x=1.5, q=[1, 0, 0, 0], ok=True)
            elif form == 1:
                w.write("s", 0, 10, {"x": 1.5, "q": np.array([1, 0, 0, 0]), "ok": True})
            elif form == 2:
                w.write(t, 0, 10, (1.5, 1, 0, 0, 0, True))
            else:
                t.write(10, (1.5, (1, 0, 0, 0), True))
        blobs.append([m for m in messages(p)[1] if m[0] == "D"])
    assert blobs[0] == blobs[1] == blobs[2] == blobs[3]


def test_padding_as_pyulog_expects(tmp_path):
    p = tmp_path / "pad.ulg"
    schema = [("a", "uint8_t"), ("_padding0", "uint8_t[3]"), ("f", "float"), ("_padding1", "uint8_t[4]")]
    with ULogWriter(p) as w:
        w.add_topic("padded", schema)
        w.write("padded", 0, 5, a=7, f=2.5)
        with pytest.raises(KeyError):
            w.write("padded", 0, 6, _padding0=(1, 2, 3))
    _, msgs = messages(p)
    assert "uint8_t[4] _padding1;" in next(m for t, m in msgs if t == "F").decode()
    d = next(m for t, m in msgs if t == "D")
    # msg_id + timestamp + a + inner padding (zeros) + f; trailing padding not written
    assert len(d) == 2 + 8 + 1 + 3 + 4
    assert d[11:14] == b"\x00\x00\x00"
    u = ULog(str(p))
    assert not u.file_corruption
    data = u.get_dataset("padded").data
    assert int(data["a"][0]) == 7 and data["f"][0] == 2.5
    assert "_padding1[0]" not in data


def test_info_params_logging_pyulog(tmp_path):
    p = tmp_path / "meta.ulg"
    with ULogWriter(p, start_timestamp_us=1000) as w:
        w.add_info("sys_name", "px4-smc")
        w.add_info("ver_sw_release", 0x010E00FF, "uint32_t")
        w.add_info("time_ref_utc", -3600, "int32_t")
        w.add_info("sys_uuid", b"\x01\x02")
        w.add_info("mass_kg", 1.5)
        with pytest.raises(ValueError, match="unique"):
            w.add_info("sys_name", "again")
        w.add_info_multiple("boot_console_output", ["a" * 70_000, "tail"])
        w.add_info_multiple("perf", "first")
        w.add_info_multiple("perf", "second")
        w.add_parameter("MC_ROLL_P", 6.5)
        w.add_parameter("MPC_XY_P", 0.95)
        w.add_parameter("SYS_AUTOSTART", 4001)
        w.add_parameter("FORCED_FLOAT", 1, type="float")
        w.add_default_parameter("MC_ROLL_P", 7.0, default_types=1)
        w.add_topic("vehicle_local_position", LPOS)
        w.write("vehicle_local_position", 0, 2000, x=1)
        w.add_parameter("MC_ROLL_P", 8.0)  # a change, in the data section
        w.add_info("late_info", "after start")
        w.log(6, "info level", 2000)
        w.log("WARNING", "warn", 2100)
        w.log("3", "err", 2200)
        w.log("DEBUG", "tagged", 2300, tag=42)
        w.write_dropout(30)
    u = ULog(str(p))
    assert not u.file_corruption
    assert u.msg_info_dict["sys_name"] == "px4-smc"
    assert u.msg_info_dict["ver_sw_release"] == 0x010E00FF
    assert u.get_version_info_str() == "v1.14.0"
    assert u.msg_info_dict["time_ref_utc"] == -3600
    assert u.msg_info_dict["sys_uuid"] == b"\x01\x02"
    assert u.msg_info_dict["mass_kg"] == 1.5
    assert u.msg_info_dict["late_info"] == "after start"
    assert "".join(u.msg_info_multiple_dict["boot_console_output"][0]) == "a" * 70_000 + "tail"
    assert u.msg_info_multiple_dict["perf"] == [["first"], ["second"]]
    assert u.initial_parameters == {
        "MC_ROLL_P": 6.5, "MPC_XY_P": np.float32(0.95), "SYS_AUTOSTART": 4001, "FORCED_FLOAT": 1.0,
    }
    assert isinstance(u.initial_parameters["SYS_AUTOSTART"], int)
    assert u.has_default_parameters
    assert u.get_default_parameters(0) == {"MC_ROLL_P": 7.0}
    assert u.changed_parameters == [(2000, "MC_ROLL_P", 8.0)]
    assert [(m.log_level, m.log_level_str(), m.timestamp, m.message) for m in u.logged_messages] == [
        (ord("6"), "INFO", 2000, "info level"),
        (ord("4"), "WARNING", 2100, "warn"),
        (ord("3"), "ERROR", 2200, "err"),
    ]
    [tagged] = u.logged_messages_tagged[42]
    assert (tagged.log_level_str(), tagged.timestamp, tagged.message) == ("DEBUG", 2300, "tagged")
    assert [d.duration for d in u.dropouts] == [30]


def test_multi_instance_and_late_subscription(tmp_path):
    p = tmp_path / "multi.ulg"
    schema = PX4_TOPIC_SCHEMAS["actuator_outputs"]
    with ULogWriter(p) as w:
        a0 = w.add_topic("actuator_outputs", schema, multi_id=0)
        w.add_topic("vehicle_local_position", LPOS)
        a0.write(100, noutputs=4, output=[1500.0] * 16)
        # a further instance of a known format may be added after start
        a1 = w.add_topic("actuator_outputs", schema, multi_id=1)
        a1.write(200, noutputs=8, output=np.arange(16.0))
        with pytest.raises(ValueError, match="before the first write"):
            w.add_topic("new_topic", LPOS)
        with pytest.raises(ValueError, match="different fields"):
            w.add_topic("actuator_outputs", LPOS, multi_id=2)
        with pytest.raises(ValueError, match="already subscribed"):
            w.add_topic("actuator_outputs", schema, multi_id=1)
    u = ULog(str(p))
    a = u.get_dataset("actuator_outputs", 0).data
    b = u.get_dataset("actuator_outputs", 1).data
    assert a["output[0]"][0] == 1500.0 and b["output[15]"][0] == 15.0
    assert int(b["noutputs"][0]) == 8
    f = load_flight(p)
    assert sorted(f.actuator_outputs) == [0, 1]
    assert f.actuator_outputs[1].output[0].tolist() == list(np.arange(16.0))


@pytest.mark.parametrize(
    "fields, match",
    [
        ([("x", "float16")], "unsupported type"),
        ([("x y", "float")], "invalid field name"),
        ([("x", "float"), ("x", "float")], "duplicate"),
        ([("x", "float"), ("timestamp", "uint64_t")], "first field"),
        ([("timestamp", "uint32_t"), ("x", "float")], "first field"),
        ([("x", "float[0]")], "array length"),
        ([], "at least one field"),
        (["x"], "pair"),
    ],
)
def test_schema_errors(tmp_path, fields, match):
    with ULogWriter(tmp_path / "e.ulg") as w:
        with pytest.raises(ValueError, match=match):
            w.add_topic("t", fields)


def test_write_errors(tmp_path):
    with ULogWriter(tmp_path / "e.ulg") as w:
        w.add_topic("t", [("u8", "uint8_t"), ("q", "float[4]"), ("f", "float")])
        with pytest.raises(KeyError, match="not added"):
            w.write("nope", 0, 1)
        with pytest.raises(KeyError, match="no field 'g'"):
            w.write("t", 0, 1, g=1.0)
        with pytest.raises(ValueError, match="expected 4 values"):
            w.write("t", 0, 1, q=(1, 2))
        with pytest.raises(ValueError, match=r"t\.u8 .*uint8_t"):
            w.write("t", 0, 1, u8=300)
        with pytest.raises(ValueError, match=r"t\.f"):
            w.write("t", 0, 1, f="text")
        with pytest.raises(ValueError, match="expected 6 flat values"):
            w.write("t", 0, 1, (1, 2))
        with pytest.raises(TypeError, match="timestamp"):
            w.write("t", 0, 1, timestamp=5)
        with pytest.raises(TypeError):
            w.write("t", 0, 1.5)  # timestamps are integer microseconds
        w.write("t", 0, 10)
        w.write("t", 0, 10)  # equal is fine
        with pytest.raises(ValueError, match="must not decrease"):
            w.write("t", 0, 9)
        with pytest.raises(ValueError, match="log level"):
            w.log(9, "x", 10)
    u = ULog(str(tmp_path / "e.ulg"))
    assert list(u.get_dataset("t").data["timestamp"]) == [10, 10]  # failed writes left nothing


def test_close_semantics(tmp_path):
    p = tmp_path / "c.ulg"
    w = ULogWriter(p)
    w.add_topic("t", LPOS)
    w.close()
    w.close()  # idempotent
    with pytest.raises(ValueError, match="closed"):
        w.write("t", 0, 1)
    f = load_flight(p)  # an empty log is a valid, non-partial flight
    assert not f.partial and f.local_position is None and f.duration == 0.0

    with pytest.raises(RuntimeError):
        with ULogWriter(p) as w:  # replaces the previous file
            w.add_topic("vehicle_local_position", LPOS)
            w.write("vehicle_local_position", 0, 1, x=1)
            raise RuntimeError("boom")
    assert w.closed
    assert len(ULog(str(p)).get_dataset("vehicle_local_position").data["x"]) == 1
    assert not [n for n in os.listdir(tmp_path) if n.endswith(".part")]


def test_flush_interval_without_background_thread(tmp_path):
    p = tmp_path / "f.ulg"
    w = ULogWriter(p, flush_interval=0.05, background_flush=False)
    w.add_topic("t", LPOS)
    w.write("t", 0, 1)
    head = p.stat().st_size
    w.write("t", 0, 2)
    assert p.stat().st_size == head  # buffered
    time.sleep(0.08)
    w.write("t", 0, 3)  # due: flushes everything so far
    assert p.stat().st_size > head
    w.close()
    assert len(ULog(str(p)).get_dataset("t").data["timestamp"]) == 3


def test_background_flush_when_idle(tmp_path):
    p = tmp_path / "bg.ulg"
    with ULogWriter(p, flush_interval=0.05) as w:
        w.add_topic("t", LPOS)
        w.write("t", 0, 1)
        size = p.stat().st_size
        deadline = time.monotonic() + 2.0
        while p.stat().st_size == size and time.monotonic() < deadline:
            time.sleep(0.01)
        assert p.stat().st_size > size, "idle data were not flushed by the background thread"
        assert len(ULog(str(p)).get_dataset("t").data["timestamp"]) == 1


def test_fast_enough(tmp_path):
    """10 topics x 250 Hz from a 1 kHz loop: the writer must not be the bottleneck."""
    p = tmp_path / "perf.ulg"
    names = list(PX4_TOPIC_SCHEMAS)[:10]
    n_steps = 2000  # 2 s at 1 kHz -> 10 topics x 500 samples at 250 Hz
    with ULogWriter(p) as w:
        topics = [w.add_topic(n, PX4_TOPIC_SCHEMAS[n]) for n in names]
        values = {t.name: tuple([0] * t.n_values) for t in topics}
        start = time.perf_counter()
        for step in range(n_steps):
            if step % 4 == 0:
                for t in topics:
                    t.write(step * 1000, values[t.name])
        elapsed = time.perf_counter() - start
    samples = 10 * n_steps // 4
    # about 2 us per sample here; 50 us would still be 8x faster than real time
    assert elapsed / samples < 50e-6, f"{elapsed / samples * 1e6:.1f} us per sample"
    assert sum(len(d.data["timestamp"]) for d in ULog(str(p)).data_list) == samples
