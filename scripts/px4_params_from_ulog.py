"""Write the PX4 parameter set the fake vehicle reports (configs/px4_params/) from a PX4 SITL log.

    python scripts/px4_params_from_ulog.py ../shared/px4-sitl-flights/sysid_sih_px4.ulg.xz \\
        --name sih_quadx --out configs/px4_params/sih_quadx.json

A ULog's header holds every parameter of the running PX4 with its type (``int32_t`` or
``float``) and its value at log start: on a SITL booted with wiped parameters these are the
airframe's defaults, i.e. what a MAVLink client reads from that PX4 with PARAM_REQUEST_LIST.
The file keeps them in the log's order (PX4 sends them sorted by name), float values as the
float32 PX4 holds. ``.ulg.xz`` is decompressed in memory. Bad input: one line, exit code 2.
"""

from __future__ import annotations

import argparse
import json
import lzma
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


class UsageError(Exception):
    pass


def read_params(path: Path) -> tuple[list[list], dict]:
    """``[[name, "INT32" | "REAL32", value], ...]`` sorted by name, and the log's info messages."""
    from px4_smc.logs.reader import ULogReadError, load_flight

    if not path.is_file():
        raise UsageError(f"{path}: no such file")
    tmp = None
    try:
        if path.suffix == ".xz":
            tmp = tempfile.NamedTemporaryFile(suffix=".ulg", delete=False)
            try:
                tmp.write(lzma.decompress(path.read_bytes()))
            except lzma.LZMAError as exc:
                raise UsageError(f"{path}: not an xz file ({exc})") from None
            tmp.close()
            src = Path(tmp.name)
        else:
            src = path
        try:
            flight = load_flight(src, extra_topics=())
        except ULogReadError as exc:
            raise UsageError(f"{path}: {exc}") from None
    finally:
        if tmp is not None:
            Path(tmp.name).unlink(missing_ok=True)
    if not flight.parameters:
        raise UsageError(f"{path}: the log holds no parameters")
    out = []
    for name in sorted(flight.parameters):
        v = flight.parameters[name]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise UsageError(f"{path}: parameter {name}: expected int32 or float, got {type(v).__name__}")
        out.append([name, "INT32" if isinstance(v, int) else "REAL32", v])
    return out, dict(flight.info)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("log", type=Path, help="a PX4 ULog (.ulg or .ulg.xz)")
    p.add_argument("--name", required=True, help="airframe name stored in the file")
    p.add_argument("--out", type=Path, required=True, help="the JSON file to write")
    args = p.parse_args(argv)
    try:
        params, info = read_params(args.log)
        doc = {
            "comment": "PX4 parameters as a PX4 SITL reports them; written by scripts/px4_params_from_ulog.py "
                       "from the named log, do not edit by hand",
            "name": args.name,
            "source": {"log": args.log.name, "px4_git": str(info.get("ver_sw", "")),
                       "sys_name": str(info.get("sys_name", ""))},
            "count": len(params),
            "params": params,
        }
        args.out.parent.mkdir(parents=True, exist_ok=True)
        # one parameter a line: the file diffs line by line when a new log is taken
        head = json.dumps({k: v for k, v in doc.items() if k != "params"}, indent=1)[:-2]
        rows = ",\n".join("  " + json.dumps(row) for row in params)
        args.out.write_text(f'{head},\n "params": [\n{rows}\n ]\n}}\n')
    except (UsageError, OSError) as exc:
        print(f"px4_params_from_ulog: {exc}", file=sys.stderr)
        return 2
    print(f"{args.out}: {len(params)} parameters from {args.log.name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
