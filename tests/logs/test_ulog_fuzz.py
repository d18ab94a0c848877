"""Fuzz-ish: mutated copies of the real PX4 log give ULogReadError or a Flight, nothing else.

Seeded, in memory, a few hundred copies: truncations at random bytes (half of
them inside the definitions section), random bit flips, overwritten blocks.
A cut that does not fall on a message boundary must be reported as partial.
Flips inside sample payloads cannot be detected (ULog has no checksums), so
for flips only the exception contract is checked.
"""

from __future__ import annotations

import random
import time
from pathlib import Path

import numpy as np
import pytest

from px4_smc.logs import Flight, ULogReadError, load_flight
from ulog_helpers import boundaries

LOG = Path(__file__).resolve().parents[2].parent / "shared" / "ulog" / "px4_real_flight_small.ulg"
N_TRUNCATE, N_FLIP, N_BLOCK = 120, 120, 60

pytestmark = pytest.mark.skipif(not LOG.exists(), reason=f"{LOG} not available")


def check(path: Path) -> Flight | None:
    """Load; accept only ULogReadError (one line, naming the file) or a coherent Flight."""
    try:
        f = load_flight(path)
    except ULogReadError as e:
        text = str(e)
        assert "\n" not in text and text.startswith(str(path) + ": ") and len(text) > len(str(path)) + 2
        return None
    assert isinstance(f, Flight)
    for series in (f.local_position, f.attitude, f.attitude_setpoint, f.rates_setpoint,
                   f.sensor_combined, f.status, *f.actuator_outputs.values()):
        if series is not None:
            n = len(series.t)
            for name, value in vars(series).items():
                if isinstance(value, np.ndarray):
                    assert len(value) == n, name
    assert all(isinstance(n, str) and "\n" not in n for n in f.notes)
    assert isinstance(f.duration, float)
    return f


def test_mutated_real_logs(tmp_path):
    raw = LOG.read_bytes()
    starts, defs_end = boundaries(raw)
    rng = random.Random(20240611)
    t0 = time.perf_counter()
    outcome = {"error": 0, "partial": 0, "clean": 0}
    path = tmp_path / "mutant.ulg"

    for i in range(N_TRUNCATE):
        cut = rng.randrange(0, defs_end + 100) if i % 2 else rng.randrange(0, len(raw))
        path.write_bytes(raw[:cut])
        f = check(path)
        if f is None:
            outcome["error"] += 1
            continue
        outcome["partial" if f.partial else "clean"] += 1
        if cut not in starts:
            assert f.partial, f"cut at byte {cut} (inside a message) not reported as partial"
            assert any("truncated" in n for n in f.notes)

    for i in range(N_FLIP):
        b = bytearray(raw)
        for _ in range(rng.randint(1, 40)):
            pos = rng.randrange(defs_end) if rng.random() < 0.4 else rng.randrange(len(b))
            b[pos] ^= 1 << rng.randrange(8)
        path.write_bytes(bytes(b))
        f = check(path)
        outcome["error" if f is None else "partial" if f.partial else "clean"] += 1

    for i in range(N_BLOCK):
        b = bytearray(raw)
        pos = rng.randrange(len(b))
        n = rng.randint(1, 4000)
        b[pos : pos + n] = rng.randbytes(n) if i % 3 else bytes(n)  # random bytes or zeros
        if i % 5 == 0:
            b = b[: rng.randrange(pos, len(b) + 1)]  # and cut
        path.write_bytes(bytes(b))
        f = check(path)
        outcome["error" if f is None else "partial" if f.partial else "clean"] += 1

    elapsed = time.perf_counter() - t0
    assert sum(outcome.values()) == N_TRUNCATE + N_FLIP + N_BLOCK
    assert outcome["error"] > 0 and outcome["partial"] > 0  # both paths exercised
    assert elapsed < 20, f"fuzz took {elapsed:.1f} s"


def test_unreadable_inputs_are_ulog_read_errors(tmp_path):
    cases = {
        "empty.ulg": b"",
        "short.ulg": b"ULog\x01\x12",
        "text.ulg": b"this is not a ULog file at all, just text\n" * 10,
        "header_only.ulg": LOG.read_bytes()[:16],
        "incompat.ulg": LOG.read_bytes()[:27] + b"\x02" + LOG.read_bytes()[28:],
    }
    for name, content in cases.items():
        p = tmp_path / name
        p.write_bytes(content)
        with pytest.raises(ULogReadError) as exc:
            load_flight(p)
        assert str(exc.value).startswith(f"{p}: ") and "\n" not in str(exc.value)
    with pytest.raises(ULogReadError, match="No such file"):
        load_flight(tmp_path / "missing.ulg")
    with pytest.raises(ULogReadError, match="not a regular file"):
        load_flight(tmp_path)
