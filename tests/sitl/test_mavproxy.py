"""MAVProxy against the fake vehicle (skipped where MAVProxy is not importable: it is not a project
dependency, its wheel pulls opencv and vtk; ``pip install --no-deps MAVProxy pyserial pynmeagps``
into a folder on PYTHONPATH is enough to run this).

MAVProxy reads the mode and every parameter (its MAVLink FTP request for @PARAM/param.pck gets
PX4's FileNotFound at once, so it falls back to PARAM_REQUEST_LIST without an FTP timeout) and
reports the GPS lock at the home altitude, as it does on PX4 SIH.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

pytest.importorskip("MAVProxy")


def test_mavproxy_reads_params_and_reports_gps_lock(vehicle_factory, udp_port, tmp_path):
    url = f"udpout://127.0.0.1:{udp_port}"
    fv = vehicle_factory(urls=[url], gcs_urls=[url], speed=1.0)
    n = len(fv.core.params)
    alt = int(fv.core.geodetic(fv.core.origin)[2])
    log = tmp_path / "mavproxy.out"
    with open(log, "w") as out:
        proc = subprocess.Popen([sys.executable, "-m", "MAVProxy.mavproxy", f"--master=udpin:127.0.0.1:{udp_port}",
                                 "--non-interactive", f"--state-basedir={tmp_path}"], stdout=out,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, cwd=tmp_path, env=dict(os.environ))
        t0 = time.monotonic()
        want = (f"Received {n} parameters", f"GPS lock at {alt} meters")
        seen_at = {}
        try:
            while time.monotonic() - t0 < 40 and len(seen_at) < len(want):
                text = log.read_text()
                for w in want:
                    if w in text:
                        seen_at.setdefault(w, time.monotonic() - t0)
                time.sleep(0.2)
        finally:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
    text = log.read_text()
    assert set(seen_at) == set(want), text[-2000:]
    # measured (this machine, MAVProxy 1.8.75): all parameters 7.0 s after start with the NAK, 15.9 s
    # with the FTP request left unanswered (MAVProxy's FTP retries, then PARAM_REQUEST_LIST)
    assert seen_at[want[0]] < 12.0, seen_at
