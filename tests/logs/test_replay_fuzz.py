"""Bad input through the CLI: mutated logs give one line and exit 2, or a result marked partial.

Seeded mutants of the real PX4 log (truncations at random bytes, half of them in
the definitions section; random byte flips; overwritten blocks) go through
``px4_smc.cli.main(["replay", ..., "--json"])`` in-process; a few go through the
console script in a subprocess, and mutants of a node log through ``--rerun``.
Never a traceback: ``main`` returns 0 (strict JSON on stdout; ``extras.partial``
true whenever the reader saw damage) or 2 (one line on stderr).
"""

from __future__ import annotations

import json
import random
import subprocess
import sys
from pathlib import Path

import pytest

from px4_smc.cli import main
from ulog_helpers import boundaries

LOG = Path(__file__).resolve().parents[2].parent / "shared" / "ulog" / "px4_real_flight_small.ulg"
N_TRUNCATE, N_FLIP, N_BLOCK = 110, 110, 60

pytestmark = pytest.mark.skipif(not LOG.exists(), reason=f"{LOG} not available")


def mutants(raw: bytes, seed: int, n_trunc: int, n_flip: int, n_block: int):
    rng = random.Random(seed)
    bounds, defs_end = boundaries(raw)
    for i in range(n_trunc):
        cut = rng.randrange(0, defs_end) if i % 2 == 0 else rng.randrange(defs_end, len(raw))
        yield f"cut@{cut}", raw[:cut], cut not in bounds and cut > 16
    for _ in range(n_flip):
        b = bytearray(raw)
        pos = [rng.randrange(len(b)) for _ in range(rng.randint(1, 20))]
        for p in pos:
            b[p] ^= 1 << rng.randrange(8)
        yield f"flip@{pos[:3]}", bytes(b), False
    for _ in range(n_block):
        b = bytearray(raw)
        p = rng.randrange(len(b))
        n = rng.randint(1, 256)
        b[p:p + n] = bytes(rng.randrange(256) for _ in range(min(n, len(b) - p)))
        yield f"block@{p}+{n}", bytes(b), False


def check_cli(capsys, argv: list[str], what: str, must_be_partial: bool) -> int:
    try:
        rc = main(argv)
    except BaseException as exc:  # pragma: no cover - the failure report
        pytest.fail(f"{what}: main raised {type(exc).__name__}: {exc}")
    cap = capsys.readouterr()
    assert rc in (0, 2), what
    if rc == 2:
        assert cap.err.count("\n") == 1 and cap.err.startswith("px4-smc: "), (what, cap.err)
        assert cap.out == "", what
        return rc
    d = json.loads(cap.out)  # strict JSON: no NaN
    assert set(d) == {"scenario", "controller", "seed", "axes", "extras"}, what
    if must_be_partial:
        assert d["extras"]["partial"] is True, what
    if d["extras"]["partial"]:
        assert "is damaged: the result is partial" in cap.err, what
    assert all(line.startswith("px4-smc: ") for line in cap.err.splitlines()), (what, cap.err)
    return rc


def test_mutated_real_log_through_main(tmp_path, capsys):
    raw = LOG.read_bytes()
    path = tmp_path / "mutant.ulg"
    counts = {0: 0, 2: 0}
    partial = 0
    for what, data, must_be_partial in mutants(raw, 20261212, N_TRUNCATE, N_FLIP, N_BLOCK):
        path.write_bytes(data)
        rc = check_cli(capsys, ["replay", str(path), "--json"], what, must_be_partial)
        counts[rc] += 1
        partial += must_be_partial
    # the reader keeps what it can: most mutants give a (partial) result, the worst a one-line error
    assert counts[0] > 50 and counts[2] >= 1, counts
    assert partial > 20


def test_mutated_real_log_compare_and_rerun(tmp_path, capsys):
    raw = LOG.read_bytes()
    path = tmp_path / "mutant.ulg"
    for what, data, must_be_partial in mutants(raw, 7, 10, 10, 5):
        path.write_bytes(data)
        try:
            rc = main(["compare", str(LOG), str(path)])
            rc2 = main(["replay", str(path), "--rerun"])
        except BaseException as exc:  # pragma: no cover
            pytest.fail(f"{what}: main raised {type(exc).__name__}: {exc}")
        err = capsys.readouterr().err
        assert rc in (0, 2) and rc2 == 2, what  # no position setpoint: --rerun always says why not
        assert all(line.startswith("px4-smc: ") for line in err.splitlines()), (what, err)


@pytest.fixture(scope="module")
def node_log(tmp_path_factory) -> Path:
    import sitl.vehicle  # noqa: F401  (our own package: an import error is a failure, not a skip)
    out = tmp_path_factory.mktemp("fly_fuzz")
    assert main(["fly", "--duration", "2", "--out", str(out)]) == 0
    return out / "step_smc_node.ulg"


def test_mutated_node_log_through_rerun(node_log, tmp_path, capsys):
    raw = node_log.read_bytes()
    path = tmp_path / "node_mutant.ulg"
    for i, (what, data, must_be_partial) in enumerate(mutants(raw, 3, 30, 30, 10)):
        path.write_bytes(data)
        figures = ["--out", str(tmp_path / "out")] if i % 25 == 20 else []  # a few with the figures too
        try:
            rc = main(["replay", str(path), "--rerun", "--json", *figures])
        except BaseException as exc:  # pragma: no cover
            pytest.fail(f"{what}: main raised {type(exc).__name__}: {exc}")
        cap = capsys.readouterr()
        assert rc in (0, 2), what
        if rc == 2:
            assert cap.err.count("\n") == 1 and cap.err.startswith("px4-smc: "), (what, cap.err)
        else:
            d = json.loads(cap.out)
            if must_be_partial:
                assert d["extras"]["partial"] is True, what
            assert isinstance(d["extras"]["rerun"]["bit_exact"], bool)


def test_mutants_via_subprocess(tmp_path):
    raw = LOG.read_bytes()
    picked = list(mutants(raw, 99, 4, 4, 2))
    for i, (what, data, must_be_partial) in enumerate(picked):
        path = tmp_path / f"m{i}.ulg"
        path.write_bytes(data)
    procs = [subprocess.Popen([sys.executable, "-m", "px4_smc.cli", "replay", str(tmp_path / f"m{i}.ulg"), "--json"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for i in range(len(picked))]
    for (what, _, must_be_partial), p in zip(picked, procs):
        out, err = p.communicate(timeout=60)
        assert "Traceback" not in err, (what, err)
        assert p.returncode in (0, 2), (what, err)
        if p.returncode == 2:
            assert err.count("\n") == 1 and err.startswith("px4-smc: "), (what, err)
        else:
            assert json.loads(out)["extras"]["partial"] or not must_be_partial, what
