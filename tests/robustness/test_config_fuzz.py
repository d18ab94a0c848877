"""Hostile YAML: seeded mutants of the shipped configs, gain files and scenarios.

`px4-smc config show --config SECTION=MUTANT` must exit 0 or 2; exit 2 prints exactly one stderr line naming
the file, never a traceback. `load_gains` and `load_scenario` must raise nothing but ConfigError.
"""

from __future__ import annotations

import contextlib
import io
import os
import random
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from px4_smc.cli import main
from px4_smc.config import CONFIG_DIR, SECTION_FILES, ConfigError
from px4_smc.gains import load_gains
from px4_smc.scenarios import load_scenario

SEED = 90210

_EVIL_VALUES = ["nan", ".nan", ".inf", "-.inf", "1e308", "1e309", "-1e309", "10" * 200, "-0.0", "0", "-1",
                "true", "null", "~", "''", "'12'", "[]", "{}", "[1, 2, 3]", "{a: 1}", "0x7fffffffffffffff",
                "!!binary aGVsbG8=", "!!set {a, b}", "2001-12-14t21:59:43.10-05:00", "!!float 'x'",
                "!!python/object/apply:os.system ['echo PWNED']", "!!python/name:os.system", "!custom 3",
                "\"\\u0000\"", "0o777", "1_000", "+.5", ".5e-3", "'\\x00'"]
_TAGS = ["!!python/object/apply:os.system ['echo PWNED']", "!!python/object/new:str [x]",
         "!!python/module:os", "!!python/tuple [1, 2]"]


def _bomb(levels: int = 5, width: int = 6) -> str:
    """A billion-laughs document (width ** levels leaves); small by default to keep CI fast."""
    lines = ["a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    for i in range(1, levels):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]")
    return "\n".join(lines) + "\n"


def _leaves(d, path=()):
    if isinstance(d, dict):
        for k, v in d.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield from _leaves(v, path + (i,))
    yield path


def _set(d, path, value):
    if not path:
        return value
    cur = d
    for k in path[:-1]:
        cur = cur[k]
    cur[path[-1]] = value
    return d


def mutate(text: str, rng: random.Random) -> tuple[str, bytes]:
    """One mutant of a YAML document: (what was done, file bytes)."""
    doc = yaml.safe_load(text)
    op = rng.choice(["value", "value", "value", "unknown_key", "drop_key", "deep", "root", "bomb", "bomb_key",
                     "tag", "binary", "flip", "truncate", "dup_key", "merge", "tabs", "huge_list", "nul"])
    if op in ("value", "unknown_key", "drop_key", "deep", "huge_list") and isinstance(doc, dict):
        paths = [p for p in _leaves(doc) if p]
        path = rng.choice(paths)
        if op == "value":
            raw = rng.choice(_EVIL_VALUES)
            # dump with a placeholder, then splice the raw YAML text in (keeps tags and specials literal)
            out = yaml.safe_dump(_set(doc, path, "@@EVIL@@"), sort_keys=False)
            return f"value {path}={raw}", out.replace("'@@EVIL@@'", raw).replace("@@EVIL@@", raw).encode()
        if op == "unknown_key":
            parent = path[:-1]
            target = doc
            for k in parent:
                target = target[k]
            if isinstance(target, dict):
                target["zz_unknown_" + str(rng.randint(0, 99))] = rng.choice([1, "x", None, [1]])
            else:
                doc["zz_unknown"] = 1
            return f"unknown key under {parent}", yaml.safe_dump(doc).encode()
        if op == "drop_key":
            target = doc
            for k in path[:-1]:
                target = target[k]
            del target[path[-1]]
            return f"drop {path}", yaml.safe_dump(doc).encode()
        if op == "deep":
            v: object = 1.0
            for _ in range(rng.choice([20, 40, 200])):
                v = [v] if rng.random() < 0.5 else {"k": v}
            return f"deep at {path}", yaml.safe_dump(_set(doc, path, v)).encode()
        return f"huge list at {path}", yaml.safe_dump(_set(doc, path, list(range(2000)))).encode()
    if op == "root":
        return "root scalar/list", rng.choice([b"42\n", b"- a\n- b\n", b"'text'\n", b"", b"---\n...\n", b"[]"])
    if op == "bomb":
        return "alias bomb document", _bomb().encode()
    if op == "bomb_key":
        key = rng.choice(list(doc)) if isinstance(doc, dict) and doc else "x"
        b = _bomb().replace("\n", "\n  ")
        return f"alias bomb under {key}", (text + f"\n{key}:\n  {b}").encode()
    if op == "tag":
        key = rng.choice(list(doc)) if isinstance(doc, dict) and doc else "x"
        return f"tag on {key}", (text + f"\n{key}: {rng.choice(_TAGS)}\n").encode()
    if op == "binary":
        return "binary junk", bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 2000)))
    if op == "flip":
        b = bytearray(text.encode())
        for _ in range(rng.randint(1, 8)):
            b[rng.randrange(len(b))] = rng.choice(b":-[]{}&*!|>'\"%@`#,? \t\n\x00\xff")
        return "byte flips", bytes(b)
    if op == "truncate":
        b = text.encode()
        return "truncated", b[: rng.randrange(len(b))]
    if op == "dup_key":
        key = rng.choice(list(doc)) if isinstance(doc, dict) and doc else "x"
        return f"duplicate key {key}", (text + f"\n{key}: 7\n").encode()
    if op == "merge":
        return "merge key", (b"base: &b {x: 1}\n" + text.encode() + b"\n<<: *b\n")
    if op == "tabs":
        return "tab indentation", text.replace("  ", "\t").encode()
    return "NUL bytes", text.encode().replace(b"\n", b"\x00\n", 3)


#: Failure signatures of known, unfixed defects (random mutants that hit them are tallied, not failed).
KNOWN: tuple[str, ...] = ()  # all fixed: huge ints, unhashable controller, !!float 'x', alias-bomb repr


def _known(failure: str) -> bool:
    return any(k in failure for k in KNOWN)


def _mutants(files, n, seed):
    rng = random.Random(seed)
    texts = {f: f.read_text() for f in files}
    for i in range(n):
        f = rng.choice(files)
        what, data = mutate(texts[f], rng)
        yield i, f, what, data


def _run_cli(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(argv)
        except SystemExit as exc:  # argparse
            rc = exc.code
    return rc, out.getvalue(), err.getvalue()


SECTIONS = [(name, CONFIG_DIR / fname) for name, (_, fname) in SECTION_FILES.items()
            if (CONFIG_DIR / fname).exists()]


def test_config_show_on_200_mutants(tmp_path):
    failures, codes = [], {0: 0, 2: 0}
    rng = random.Random(SEED)
    for i in range(200):
        section, src = rng.choice(SECTIONS)
        what, data = mutate(src.read_text(), rng)
        path = tmp_path / f"m{i:03d}_{section}.yaml"
        path.write_bytes(data)
        try:
            rc, out, err = _run_cli(["config", "show", "--config", f"{section}={path}"])
        except Exception as exc:  # noqa: BLE001 - the point of the test
            failures.append(f"#{i} {section} {what}: {type(exc).__name__}: {str(exc)[:120]}")
            continue
        if rc == 2:
            lines = err.splitlines()
            if len(lines) != 1 or str(path) not in lines[0] or "Traceback" in err:
                failures.append(f"#{i} {section} {what}: exit 2 with stderr {err[:300]!r}")
        elif rc != 0:
            failures.append(f"#{i} {section} {what}: exit {rc}, stderr {err[:200]!r}")
        elif "PWNED" in out:
            failures.append(f"#{i} {section} {what}: a python tag was executed")
        codes[rc] = codes.get(rc, 0) + 1
    failures = [f for f in failures if not _known(f)]
    assert not failures, "\n".join(failures)
    assert codes[2] > 100  # most mutants are bad, and were refused


def _loader_check(loader, files, n, seed, tmp_path):
    failures = []
    for i, f, what, data in _mutants(files, n, seed):
        path = tmp_path / f"{f.stem}_m{i:03d}.yaml"
        path.write_bytes(data)
        try:
            loader(path)
        except ConfigError as exc:
            msg = str(exc)
            if "\n" in msg or str(path) not in msg:
                failures.append(f"#{i} {f.name} {what}: message {msg[:200]!r}")
        except Exception as exc:  # noqa: BLE001
            failures.append(f"#{i} {f.name} {what}: {type(exc).__name__}: {str(exc)[:160]}")
    return failures


def test_gain_files_raise_only_config_error(tmp_path):
    files = sorted((CONFIG_DIR / "gains").glob("*.yaml"))
    failures = [f for f in _loader_check(load_gains, files, 100, SEED + 1, tmp_path) if not _known(f)]
    assert not failures, "\n".join(failures)


def test_scenarios_raise_only_config_error(tmp_path):
    files = sorted((CONFIG_DIR / "scenarios").glob("*.yaml"))
    failures = [f for f in _loader_check(load_scenario, files, 100, SEED + 2, tmp_path) if not _known(f)]
    assert not failures, "\n".join(failures)


def test_console_behaviour_20_mutants(tmp_path):
    """The real console script path: exit code and stderr as a user sees them."""
    rng = random.Random(SEED + 3)
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    procs = []
    for i in range(20):
        section, src = rng.choice(SECTIONS)
        what, data = mutate(src.read_text(), rng)
        path = tmp_path / f"c{i:02d}_{section}.yaml"
        path.write_bytes(data)
        cmd = [sys.executable, "-m", "px4_smc.cli", "config", "show", "--config", f"{section}={path}"]
        procs.append((i, section, what, path, subprocess.Popen(cmd, stdout=subprocess.PIPE,
                                                               stderr=subprocess.PIPE, env=env)))
    failures = []
    for i, section, what, path, p in procs:
        out, err = p.communicate(timeout=60)
        err_s = err.decode(errors="replace")
        if _known(err_s):
            continue
        if p.returncode not in (0, 2) or "Traceback" in err_s or b"PWNED" in out:
            failures.append(f"#{i} {section} {what}: exit {p.returncode}, stderr {err_s[:300]!r}")
        elif p.returncode == 2 and (len(err_s.splitlines()) != 1 or str(path) not in err_s):
            failures.append(f"#{i} {section} {what}: stderr {err_s[:300]!r}")
    assert not failures, "\n".join(failures)


# ------------------------------------------------------------------ reproducers of the defects found
HUGE = "1" + "0" * 400


def test_huge_integer_is_a_config_error(tmp_path):
    p = tmp_path / "home.yaml"
    p.write_text((CONFIG_DIR / "home.yaml").read_text().replace("gravity: 9.81", f"gravity: {HUGE}"))
    rc, _, err = _run_cli(["config", "show", "--config", f"home={p}"])
    assert rc == 2 and str(p) in err


def test_huge_integer_gain_is_a_config_error(tmp_path):
    p = tmp_path / "g.yaml"
    p.write_text((CONFIG_DIR / "gains" / "smc_paper.yaml").read_text().replace("a1: 3.5524", f"a1: {HUGE}"))
    with pytest.raises(ConfigError):
        load_gains(p)


@pytest.mark.parametrize("value", ["{a: 1}", "[smc]"])
def test_non_scalar_controller_is_a_config_error(tmp_path, value):
    p = tmp_path / "g.yaml"
    p.write_text(f"controller: {value}\ngains: {{}}\n")
    with pytest.raises(ConfigError):
        load_gains(p)


def test_alias_bomb_under_a_key_is_refused_quickly(tmp_path):
    import time

    p = tmp_path / "home.yaml"
    text = (CONFIG_DIR / "home.yaml").read_text()
    p.write_text(text.replace("gravity: 9.81", "gravity:\n  " + _bomb(8, 8).replace("\n", "\n  ") + "\n"))
    t0 = time.perf_counter()
    rc, _, err = _run_cli(["config", "show", "--config", f"home={p}"])
    assert rc == 2 and str(p) in err
    assert time.perf_counter() - t0 < 0.5


def test_bad_float_tag_is_a_config_error(tmp_path):
    p = tmp_path / "home.yaml"
    p.write_text((CONFIG_DIR / "home.yaml").read_text().replace("gravity: 9.81", "gravity: !!float 'x'"))
    rc, _, err = _run_cli(["config", "show", "--config", f"home={p}"])
    assert rc == 2 and str(p) in err
