"""Crash safety of ULogWriter: kill -9, idle flushing, write errors (full disk)."""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
from pyulog import ULog

from px4_smc.logs import ULogWriteError, ULogWriter, load_flight
from px4_smc.logs import ulog_writer

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals and rlimits")

CHILD_PRELUDE = """
import sys, time
from px4_smc.logs import ULogWriter, ULogWriteError
path = sys.argv[1]
"""

REALTIME_CHILD = CHILD_PRELUDE + """
w = ULogWriter(path, start_timestamp_us=0, flush_interval=0.2)
lpos = w.add_topic("crash_counter", [("x", "float"), ("k", "uint32_t")])
att = w.add_topic("vehicle_attitude", [("q", "float[4]")])
w.add_info("sys_name", "kill test")
w.start()
t0 = time.monotonic()
k = 0
while True:
    ts = int((time.monotonic() - t0) * 1e6)
    lpos.write(ts, (k * 0.5, k))
    att.write(ts, ((1.0, 0.0, 0.0, 0.0),))
    if k % 10 == 0:
        print(ts, flush=True)
    k += 1
    time.sleep(0.004)  # ~250 Hz
"""

IDLE_CHILD = CHILD_PRELUDE + """
w = ULogWriter(path, flush_interval=0.2)
t = w.add_topic("crash_counter", [("x", "float"), ("k", "uint32_t")])
for k in range(50):
    t.write(1000 * k, (k * 0.5, k))
print("written", flush=True)
time.sleep(60)  # idle, never closes: only the background flush can save the data
"""

FSIZE_CHILD = CHILD_PRELUDE + """
import resource, signal
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # get EFBIG instead of being killed
limit = int(sys.argv[2])
resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
w = ULogWriter(path, flush_interval=10.0, background_flush=False)
t = w.add_topic("crash_counter", [("x", "float"), ("k", "uint32_t")])
w.add_info("sys_name", "x" * 300)
last_ok = -1
try:
    w.start()
    for k in range(100000):
        t.write(1000 * k, (k * 0.5, k))
        if k % 37 == 36:
            w.flush()
            last_ok = k
    print("NO ERROR", flush=True)
except ULogWriteError as e:
    print("ERR", e.errno, last_ok, str(e), flush=True)
try:
    w.close()
    print("CLOSED", flush=True)
except ULogWriteError as e:
    print("CLOSE ERR", str(e), flush=True)
"""


def spawn(code: str, *args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(code), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_kill_9_leaves_a_readable_log(tmp_path):
    path = tmp_path / "killed.ulg"
    proc = spawn(REALTIME_CHILD, str(path))
    try:
        last_reported = None
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            last_reported = int(line)
            if last_reported >= 1_500_000:  # 1.5 s of logging
                break
        assert last_reported is not None and last_reported >= 1_500_000, proc.stderr.read()
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == -signal.SIGKILL

    u = ULog(str(path))
    assert not u.file_corruption
    assert u.msg_info_dict["sys_name"] == "kill test"
    d = u.get_dataset("crash_counter").data
    k = d["k"].astype(np.int64)
    np.testing.assert_array_equal(k, np.arange(len(k)))  # nothing lost or garbled in between
    np.testing.assert_array_equal(d["x"], np.float32(k * 0.5))
    assert np.all(np.diff(d["timestamp"].astype(np.int64)) >= 0)
    # everything written up to 1 s before the kill is in the file
    assert int(d["timestamp"][-1]) >= last_reported - 1_000_000
    assert len(u.get_dataset("vehicle_attitude").data["timestamp"]) >= len(k) - 1

    f = load_flight(path, extra_topics=["crash_counter"])  # partial only if the kill cut a write
    assert len(f.extra[("crash_counter", 0)].t) == len(k)


def test_idle_data_reach_the_disk_before_kill(tmp_path):
    path = tmp_path / "idle.ulg"
    proc = spawn(IDLE_CHILD, str(path))
    try:
        assert proc.stdout.readline().strip() == "written", proc.stderr.read()
        time.sleep(0.7)  # > flush_interval: the background thread must have flushed
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    d = ULog(str(path)).get_dataset("crash_counter").data
    assert d["k"].tolist() == list(range(50))
    assert not load_flight(path, extra_topics=["crash_counter"]).partial


@pytest.mark.skipif(not hasattr(signal, "SIGXFSZ"), reason="needs RLIMIT_FSIZE")
def test_file_size_limit_during_definitions(tmp_path):
    path = tmp_path / "head.ulg"
    proc = spawn(FSIZE_CHILD, str(path), "200")  # smaller than the definitions section
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    first = out.splitlines()[0]
    assert first.startswith(f"ERR {errno.EFBIG} -1 {path}: could not write the ULog definitions section")
    assert not path.exists()  # no half-written head at the target
    assert os.listdir(tmp_path) == []  # and no temporary file left behind


@pytest.mark.skipif(not hasattr(signal, "SIGXFSZ"), reason="needs RLIMIT_FSIZE")
def test_file_size_limit_during_data(tmp_path):
    path = tmp_path / "data.ulg"
    limit = 20_000
    proc = spawn(FSIZE_CHILD, str(path), str(limit))
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    lines = out.splitlines()
    tag, code, last_ok, *msg = lines[0].split(" ", 3)
    assert (tag, int(code)) == ("ERR", errno.EFBIG), lines
    assert str(path) in msg[0] and "could not append" in msg[0]
    assert lines[1].startswith("CLOSE ERR")  # close reports the error again, does not hide it
    assert path.stat().st_size <= limit
    u = ULog(str(path))
    assert not u.file_corruption
    k = u.get_dataset("crash_counter").data["k"].tolist()
    assert k == list(range(int(last_ok) + 1))  # all flushed data, nothing half-written
    f = load_flight(path, extra_topics=["crash_counter"])
    assert not f.partial and len(f.extra[("crash_counter", 0)].t) == len(k)


def test_enospc_mid_write_keeps_file_parseable(tmp_path, monkeypatch):
    path = tmp_path / "full.ulg"
    real = ulog_writer._Sink._write_all
    calls = {"n": 0}

    def flaky(fd, data):
        calls["n"] += 1
        if calls["n"] >= 3:  # head and first flush succeed; then the disk is full
            os.write(fd, bytes(data)[: len(data) // 2])  # half a buffer reaches the disk
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real(fd, data)

    monkeypatch.setattr(ulog_writer._Sink, "_write_all", staticmethod(flaky))
    w = ULogWriter(path, background_flush=False)
    t = w.add_topic("crash_counter", [("x", "float")])
    t.write(1, (1.0,))
    w.flush()
    t.write(2, (2.0,))
    with pytest.raises(ULogWriteError) as exc:
        w.flush()
    assert exc.value.errno == errno.ENOSPC
    assert str(exc.value).startswith(f"{path}: could not append")
    assert "No space left on device" in str(exc.value)
    with pytest.raises(ULogWriteError):
        t.write(3, (3.0,))  # the writer refuses further data
    with pytest.raises(ULogWriteError):
        w.close()
    monkeypatch.undo()
    u = ULog(str(path))
    assert not u.file_corruption
    assert u.get_dataset("crash_counter").data["x"].tolist() == [1.0]
    assert not load_flight(path, extra_topics=["crash_counter"]).partial


def test_unwritable_directory_is_a_clear_error(tmp_path):
    path = tmp_path / "missing_dir" / "x.ulg"
    w = ULogWriter(path)
    w.add_topic("t", [("x", "float")])
    with pytest.raises(ULogWriteError, match="could not write the ULog definitions section"):
        w.start()
    assert isinstance(ULogWriteError(path, "x"), OSError)
