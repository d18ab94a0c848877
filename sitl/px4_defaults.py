"""PX4's parameter set as a PX4 SITL reports it, kept as data (configs/px4_params/).

``configs/px4_params/sih_quadx.json`` is written by ``scripts/px4_params_from_ulog.py``
from a real PX4 SIH log (PX4 main f2471861, airframe 10040, parameters wiped before
boot): the 901 parameters that PX4 reports with PARAM_REQUEST_LIST, with their types and
the airframe's defaults. The fake vehicle reports all of them; those it acts on are listed
in :data:`ACTED_ON` (see docs/fake-vehicle.md), the others are stored and returned.
"""

from __future__ import annotations

import json
from pathlib import Path

from px4_smc.config import CONFIG_DIR

__all__ = ["PX4_PARAM_DIR", "load_px4_params", "BOUNDS", "ACTED_ON"]

PX4_PARAM_DIR = CONFIG_DIR / "px4_params"

#: PX4's metadata ranges (``@min`` / ``@max`` in PX4's *_params.c) of the data parameters the fake acts on.
BOUNDS = {
    "NAV_ACC_RAD": (0.05, 200.0), "NAV_MC_ALT_RAD": (0.05, 200.0), "MPC_XY_CRUISE": (3.0, 20.0),
    "MPC_Z_V_AUTO_UP": (0.5, 8.0), "MPC_Z_V_AUTO_DN": (0.5, 4.0), "MPC_TKO_SPEED": (1.0, 5.0),
    "MPC_ACC_HOR": (2.0, 15.0), "MPC_ACC_UP_MAX": (2.0, 15.0), "MPC_ACC_DOWN_MAX": (2.0, 15.0),
    "MPC_YAWRAUTO_MAX": (5.0, 360.0), "MPC_LAND_ALT1": (0.0, 122.0), "MPC_LAND_ALT2": (0.0, 122.0),
    "NAV_RCL_ACT": (1, 6),
}

#: Data parameters with a behaviour in the fake vehicle (beyond those of sitl.core's own table).
ACTED_ON = ("NAV_ACC_RAD", "NAV_MC_ALT_RAD", "MPC_XY_CRUISE", "MPC_Z_V_AUTO_UP", "MPC_Z_V_AUTO_DN",
            "MPC_TKO_SPEED", "MPC_ACC_HOR", "MPC_ACC_UP_MAX", "MPC_ACC_DOWN_MAX", "MPC_YAWRAUTO_MAX",
            "MPC_LAND_ALT1", "MPC_LAND_ALT2")


def load_px4_params(name: str = "sih_quadx") -> list[tuple[str, bool, float]]:
    """``(name, is_int32, value)`` of every parameter in configs/px4_params/NAME.json, in file order.

    Raises ValueError (one line: file and what is wrong) on a malformed file.
    """
    path = Path(name) if str(name).endswith(".json") else PX4_PARAM_DIR / f"{name}.json"
    try:
        doc = json.loads(path.read_text())
        rows = doc["params"]
        out = []
        for row in rows:
            pname, ptype, value = row
            if ptype not in ("INT32", "REAL32") or not isinstance(pname, str) or not 0 < len(pname) <= 16:
                raise ValueError(f"bad row {row!r}")
            out.append((pname, ptype == "INT32", int(value) if ptype == "INT32" else float(value)))
    except (OSError, KeyError, TypeError, ValueError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: expected a px4_params file ({exc})") from None
    return out
