#!/usr/bin/env python3
"""Write the estimator's golden file from a reference checkout (issue 15/17: one compiled EKF).

    git worktree add /tmp/ekf_ref 6c005b5
    git -C /tmp/ekf_ref cherry-pick -n 5f70300   # the SMC's thrust-model change, which the closed loop flies,
    git -C /work/main show dd4b54d -- px4_smc/control/smc.py | git -C /tmp/ekf_ref apply --index   # and its clip
    PYTHONPATH=/tmp/ekf_ref python scripts/make_ekf_golden.py [--out tests/data/ekf_golden_6c005b5.npz]

Runs the flights of ``tests/ekf_golden.py`` with whatever ``px4_smc`` is first on the path (the
plain-Python EKF of commit 6c005b5 for the shipped file) and saves them, with the source
directory and its git commit, to an ``.npz`` that ``tests/test_ekf_golden.py`` compares with.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "tests" / "data" / "ekf_golden_6c005b5.npz"))
    a = ap.parse_args()
    sys.path.append(str(ROOT / "tests"))
    import ekf_golden  # noqa: E402

    import px4_smc
    from px4_smc.config import load_config

    src = Path(px4_smc.__file__).resolve().parents[1]
    commit = subprocess.run(["git", "-C", str(src), "rev-parse", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    cfg = load_config()
    data = {name: fn(cfg) for name, fn in ekf_golden.RUNS.items()}
    np.savez_compressed(a.out, commit=np.array(commit), **data)
    print(f"{a.out}: px4_smc of {src} at {commit}; " + ", ".join(f"{k} {v.shape}" for k, v in data.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
