"""px4-smc fly --sched-fifo: refused where a real-time class would take a core (the lockstep fake vehicle)."""

import subprocess
import sys


def test_sched_fifo_refused_with_the_lockstep_fake_vehicle():
    out = subprocess.run([sys.executable, "-m", "px4_smc.cli", "fly", "--sched-fifo", "10", "--duration", "1"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode != 0 and "--sched-fifo" in out.stderr and "lockstep" in out.stderr
