"""configs/px4_params/sih_quadx.json is PX4 SIH's parameter set as its log holds it, and the fake
vehicle reports every one of those parameters with PX4's type (golden: the real SIH log in ../shared)."""

from __future__ import annotations

import importlib.util
import json
import struct
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as M

from sitl.core import VehicleCore
from sitl.params import INT32, REAL32
from sitl.px4_defaults import PX4_PARAM_DIR, load_px4_params

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared"
LOG = SHARED / "px4-sitl-flights" / "sysid_sih_px4.ulg.xz"


def _script():
    spec = importlib.util.spec_from_file_location("px4_params_from_ulog", ROOT / "scripts" / "px4_params_from_ulog.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.skipif(not LOG.exists(), reason="../shared/px4-sitl-flights/sysid_sih_px4.ulg.xz not present")
def test_data_file_is_the_logs_parameter_set():
    rows, info = _script().read_params(LOG)
    doc = json.loads((PX4_PARAM_DIR / "sih_quadx.json").read_text())
    assert doc["source"] == {"log": LOG.name, "px4_git": info["ver_sw"], "sys_name": "PX4"}
    assert doc["params"] == rows and doc["count"] == len(rows) == 901


def test_fake_reports_every_px4_parameter_with_its_type():
    core = VehicleCore()
    px4 = load_px4_params()
    for name, is_int, value in px4:
        assert name in core.params, name
        assert core.params.specs[name].type == (INT32 if is_int else REAL32), name
    # what the fake does not fly is PX4's default; what it flies is its own law's value
    assert core.params["NAV_RCL_ACT"] == 2 and core.params["RTL_RETURN_ALT"] == 30.0
    assert core.params["MPC_THR_HOVER"] == pytest.approx(core.hover)
    # PARAM_VALUE of an INT32 parameter: bytewise, as PX4
    mav = M.MAVLink(None, srcSystem=255, srcComponent=190)
    core.outbox.clear()
    core.handle(M.MAVLink(None).decode(bytearray(mav.param_request_read_encode(1, 1, b"NAV_RCL_ACT", -1).pack(mav))))
    (pv,) = [m for m, _ in core.outbox if m.get_type() == "PARAM_VALUE"]
    assert pv.param_type == M.MAV_PARAM_TYPE_INT32 and struct.unpack("<i", struct.pack("<f", pv.param_value)) == (2,)
    # an INT32 parameter keeps int32 values (3.4e38 was stored and its echo could not be encoded)
    core.outbox.clear()
    core.handle(M.MAVLink(None).decode(bytearray(mav.param_set_encode(1, 1, b"SENS_MAG_MODE", 3.4e38, 255)
                                                 .pack(mav))))
    assert core.params["SENS_MAG_MODE"] == dict((n, v) for n, _, v in px4)["SENS_MAG_MODE"]


def test_script_bad_input_one_line_exit_2(tmp_path, capsys):
    mod = _script()
    assert mod.main([str(tmp_path / "none.ulg"), "--name", "x", "--out", str(tmp_path / "o.json")]) == 2
    bad = tmp_path / "bad.ulg.xz"
    bad.write_bytes(b"not xz")
    assert mod.main([str(bad), "--name", "x", "--out", str(tmp_path / "o.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all("Traceback" not in e for e in err) and "none.ulg" in err[0] and "xz" in err[1]
