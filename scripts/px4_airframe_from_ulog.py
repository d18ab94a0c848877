"""Write a PX4 airframe file (configs/px4_airframes/) from a PX4 SITL log.

    python scripts/px4_airframe_from_ulog.py sysid_sih_px4.ulg --out configs/px4_airframes/sih_quadx.yaml
    python scripts/px4_airframe_from_ulog.py sysid_jmavsim_px4.ulg --vehicle jmavsim_iris \\
        --motor-tau 0.005 --out configs/px4_airframes/jmavsim_iris.yaml

Every PX4 number is read from the log's parameters (``ULog.initial_parameters``): the
attitude and rate controllers, hover thrust and thrust curve, the gyro filters, the
control-allocation geometry. The vehicle is the simulator's: SIH's comes from its SIH_*
parameters (mass, inertia, rotor thrust and torque, arm, linear drag, rotor time constant);
jMAVSim keeps its model in Java, so ``--vehicle`` names a profile (configs/vehicles/) holding
jMAVSim's built-in quadrotor and ``--motor-tau`` its rotor time constant.

Measured on the log and written under ``identified`` (the simulation does not read them):
how well PX4's allocation computed from the CA_* parameters reproduces the logged
actuator_motors; the yaw-torque low-pass (fit of vehicle_torque_setpoint yaw to the rate
PID through a first-order filter at each candidate cutoff); the time from the logged attitude
setpoint step to the rate-setpoint response. Bad input: one line, exit code 2.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

#: PX4 parameters the fake vehicle's inner loop acts on (or that document the airframe).
PX4_NAMES = (
    "SYS_AUTOSTART", "MC_ROLL_P", "MC_PITCH_P", "MC_YAW_P", "MC_YAW_WEIGHT",
    "MC_ROLLRATE_MAX", "MC_PITCHRATE_MAX", "MC_YAWRATE_MAX",
    "MC_ROLLRATE_P", "MC_ROLLRATE_I", "MC_ROLLRATE_D", "MC_ROLLRATE_FF", "MC_ROLLRATE_K",
    "MC_PITCHRATE_P", "MC_PITCHRATE_I", "MC_PITCHRATE_D", "MC_PITCHRATE_FF", "MC_PITCHRATE_K",
    "MC_YAWRATE_P", "MC_YAWRATE_I", "MC_YAWRATE_D", "MC_YAWRATE_FF", "MC_YAWRATE_K",
    "MC_RR_INT_LIM", "MC_PR_INT_LIM", "MC_YR_INT_LIM", "MC_YAW_TQ_CUTOFF", "MC_AIRMODE",
    "MPC_THR_HOVER", "MPC_THR_MIN", "MPC_THR_MAX", "MPC_TILTMAX_AIR", "MPC_MAN_Y_MAX", "THR_MDL_FAC",
    "IMU_GYRO_CUTOFF", "IMU_DGYRO_CUTOFF", "IMU_GYRO_RATEMAX", "IMU_INTEG_RATE", "EKF2_PREDICT_US",
    "CA_AIRFRAME", "CA_METHOD", "CA_ROTOR_COUNT",
)
_ROTOR_FIELDS = ("PX", "PY", "PZ", "AX", "AY", "AZ", "CT", "KM")
_SIH = ("SIH_MASS", "SIH_IXX", "SIH_IYY", "SIH_IZZ", "SIH_T_MAX", "SIH_Q_MAX", "SIH_L_ROLL", "SIH_L_PITCH",
        "SIH_KDV", "SIH_KDW", "SIH_T_TAU")
_TOPICS = ["vehicle_attitude_setpoint", "vehicle_rates_setpoint", "vehicle_torque_setpoint",
           "vehicle_thrust_setpoint", "vehicle_angular_velocity", "actuator_motors"]


class UsageError(Exception):
    pass


def px4_params(params: dict) -> dict:
    """The inner-loop parameters (and the rotor geometry) from a log's parameter set."""
    out = {}
    for n in PX4_NAMES:
        if n not in params:
            raise UsageError(f"parameter {n} not in the log (not a PX4 multicopter log?)")
        out[n] = params[n]
    for i in range(int(params["CA_ROTOR_COUNT"])):
        for f in _ROTOR_FIELDS:
            out[f"CA_ROTOR{i}_{f}"] = params[f"CA_ROTOR{i}_{f}"]
        out[f"CA_R{i}_SLEW"] = params.get(f"CA_R{i}_SLEW", 0.0)
    return {k: (int(v) if isinstance(v, (int, np.integer)) else round(float(v), 7)) for k, v in out.items()}


def sih_vehicle(params: dict) -> tuple[dict, dict]:
    """SIH's vehicle in the plant's terms, and its rotor lag and linear drag."""
    missing = [n for n in _SIH if n not in params]
    if missing:
        raise UsageError(f"not a SIH log (no {missing[0]}): give --vehicle PROFILE for this simulator")
    if not math.isclose(params["SIH_L_ROLL"], params["SIH_L_PITCH"], rel_tol=1e-6):
        raise UsageError("SIH_L_ROLL != SIH_L_PITCH: the plant's quad X is symmetric")
    r = lambda n: round(float(params[n]), 7)  # noqa: E731
    vehicle = {"mass": r("SIH_MASS"), "arm_length": round(float(params["SIH_L_ROLL"]) * math.sqrt(2.0), 7),
               "Jx": r("SIH_IXX"), "Jy": r("SIH_IYY"), "Jz": r("SIH_IZZ"), "K1": 0.0, "K2": 0.0,
               "T_max": r("SIH_T_MAX"), "Q_max": r("SIH_Q_MAX"), "pwm_max": 2000.0, "pwm_min": 1000.0}
    motor = {"time_constant": r("SIH_T_TAU"), "linear_drag": r("SIH_KDV"), "linear_rot_drag": r("SIH_KDW")}
    return vehicle, motor


def _series(ulog) -> dict:
    t0 = ulog.start_timestamp
    d = {}
    for ds in ulog.data_list:
        if ds.name in _TOPICS and ds.multi_id == 0:
            x = dict(ds.data)
            x["t"] = (x["timestamp"].astype(np.int64) - t0) * 1e-6
            x["ts"] = (x.get("timestamp_sample", x["timestamp"]).astype(np.int64) - t0) * 1e-6
            d[ds.name] = x
    return d


def identify(ulog, px4: dict) -> dict:
    """What the log shows of PX4's allocation, yaw-torque filter and setpoint-to-response time."""
    from px4_smc.model.px4_airframe import allocation_matrix

    d = _series(ulog)
    out: dict = {}
    if all(k in d for k in ("actuator_motors", "vehicle_torque_setpoint", "vehicle_thrust_setpoint")):
        am, tq, th = d["actuator_motors"], d["vehicle_torque_setpoint"], d["vehicle_thrust_setpoint"]
        j = np.clip(np.searchsorted(tq["ts"], am["ts"]), 0, len(tq["ts"]) - 1)
        k = np.clip(np.searchsorted(th["ts"], am["ts"]), 0, len(th["ts"]) - 1)
        ok = (np.abs(tq["ts"][j] - am["ts"]) < 1e-4) & (np.abs(th["ts"][k] - am["ts"]) < 1e-4)
        X = np.stack([tq["xyz[0]"][j], tq["xyz[1]"][j], tq["xyz[2]"][j], -th["xyz[2]"][k]], 1)[ok]
        n = int(px4["CA_ROTOR_COUNT"])
        Y = np.stack([am[f"control[{i}]"] for i in range(n)], 1)[ok]
        inside = (Y.min(1) > 0.02) & (Y.max(1) < 0.98)
        pred = X[inside] @ allocation_matrix(px4).T
        out["allocation_check"] = {"samples": int(inside.sum()),
                                   "max_abs_error": round(float(np.max(np.abs(pred - Y[inside]))), 5)}
    if all(k in d for k in ("vehicle_torque_setpoint", "vehicle_rates_setpoint", "vehicle_angular_velocity")):
        tq, rs, av = d["vehicle_torque_setpoint"], d["vehicle_rates_setpoint"], d["vehicle_angular_velocity"]
        t0, t1 = max(rs["t"][0], av["ts"][0]) + 5.0, min(rs["t"][-1], av["ts"][-1]) - 5.0
        dt = 0.004
        tg = np.arange(t0, t1, dt)
        e = np.interp(tg, rs["t"], rs["yaw"]) - np.interp(tg, av["ts"], av["xyz[2]"])
        u = np.interp(tg, tq["ts"], tq["xyz[2]"])
        pid = px4["MC_YAWRATE_K"] * (px4["MC_YAWRATE_P"] * e + np.cumsum(px4["MC_YAWRATE_I"] * e * dt))
        fits = {}
        for fc in (0.0, 1.0, 2.0, 3.0, 5.0, 10.0):
            y = pid.copy()
            if fc > 0:
                a, s = dt / (dt + 1.0 / (2 * math.pi * fc)), pid[0]
                for i, v in enumerate(pid):
                    s += a * (v - s)
                    y[i] = s
            X = np.stack([y, np.ones_like(y)], 1)
            c, *_ = np.linalg.lstsq(X, u, rcond=None)
            r = u - X @ c
            fits[fc] = (1.0 - float(r @ r) / float(((u - u.mean()) ** 2).sum()), float(c[0]))
        best = max(fits, key=lambda f: fits[f][0])
        out["yaw_torque_lowpass"] = {"best_cutoff_hz": best, "r2": round(fits[best][0], 4),
                                     "gain": round(fits[best][1], 3), "r2_unfiltered": round(fits[0.0][0], 4)}
    if "vehicle_attitude_setpoint" in d and "vehicle_rates_setpoint" in d:
        sp, rs = d["vehicle_attitude_setpoint"], d["vehicle_rates_setpoint"]
        from px4_smc.frames import quats_to_euler

        q = np.stack([sp[f"q_d[{i}]"] for i in range(4)], 1)
        eul = np.degrees(np.stack(quats_to_euler(q)))
        lags = []
        for ax, name in ((0, "roll"), (1, "pitch")):
            for j in np.where(np.abs(np.diff(eul[ax])) > 3.0)[0]:
                t_step, amp = sp["t"][j + 1], math.radians(eul[ax][j + 1] - eul[ax][j])
                r = rs[name]
                if abs(amp) < math.radians(5.0):
                    continue
                m = np.where((rs["t"] > t_step - 0.1) & (rs["t"] < t_step + 0.1)
                             & (np.sign(amp) * r > 0.25 * abs(amp) * px4["MC_ROLL_P"]))[0]
                if len(m):
                    lags.append(float(rs["t"][m[0]] - t_step))
        if lags:
            out["rate_response_after_logged_step_s"] = {"min": round(min(lags), 3), "max": round(max(lags), 3),
                                                        "steps": len(lags)}
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("log", help="PX4 .ulg")
    p.add_argument("--out", required=True, help="airframe YAML to write")
    p.add_argument("--name", help="airframe name (default: the output file's stem)")
    p.add_argument("--vehicle", help="vehicle profile (configs/vehicles/NAME.yaml) for a simulator without "
                                     "SIH_* parameters (jMAVSim)")
    p.add_argument("--motor-tau", type=float, help="rotor time constant (s) with --vehicle")
    p.add_argument("--command-delay", type=float,
                   help="the inner loop's latency the fake's PX4 emulation lacks on this simulator (s), written as "
                        "motor.command_delay (docs/px4-sitl.md, jMAVSim: 0.008)")
    p.add_argument("--description", default="")
    p.add_argument("--sensors", help="the simulator's sensor file (configs/px4_sensors/NAME.yaml, e.g. sih): "
                                     "written as the airframe's sensors key (the log holds no noise figures)")
    args = p.parse_args(argv)
    try:
        return _run(args)
    except UsageError as exc:
        print(f"px4_airframe_from_ulog: {exc}", file=sys.stderr)
        return 2


def _run(args) -> int:
    import yaml

    from px4_smc.config import ConfigError, read_yaml

    path = Path(args.log)
    if not path.is_file():
        raise UsageError(f"{args.log}: no such file")
    if args.motor_tau is not None and not (math.isfinite(args.motor_tau) and args.motor_tau >= 0):
        raise UsageError(f"--motor-tau: expected a number >= 0 (s), got {args.motor_tau!r}")
    if args.command_delay is not None and not (math.isfinite(args.command_delay) and args.command_delay >= 0):
        raise UsageError(f"--command-delay: expected a number >= 0 (s), got {args.command_delay!r}")
    try:
        from pyulog import ULog

        ulog = ULog(str(path), _TOPICS)
    except Exception as exc:  # pyulog raises a variety of errors on a bad file
        raise UsageError(f"{args.log}: not a readable ULog ({type(exc).__name__})") from None
    params = ulog.initial_parameters
    px4 = px4_params(params)
    if args.vehicle:
        from px4_smc.config import CONFIG_DIR

        vp = Path(args.vehicle) if args.vehicle.endswith((".yaml", ".yml")) else \
            CONFIG_DIR / "vehicles" / f"{args.vehicle}.yaml"
        try:
            prof = read_yaml(vp)
        except ConfigError as exc:
            raise UsageError(str(exc)) from None
        if not isinstance(prof, dict) or not isinstance(prof.get("vehicle"), dict):
            raise UsageError(f"{vp}: vehicle: expected a mapping")
        vehicle = dict(prof["vehicle"])
        motor = {"time_constant": float(args.motor_tau or 0.0), "linear_drag": 0.0, "linear_rot_drag": 0.0}
        vsrc = f"profile {vp.relative_to(ROOT) if vp.is_relative_to(ROOT) else vp}" + \
            (f", rotor time constant {args.motor_tau} s (--motor-tau)" if args.motor_tau is not None else "")
    else:
        vehicle, motor = sih_vehicle(params)
        vsrc = "the log's SIH_* parameters"
    if args.command_delay:
        motor["command_delay"] = float(args.command_delay)
    name = args.name or Path(args.out).stem
    info = ulog.msg_info_dict
    data = {
        "name": name,
        "description": args.description or f"PX4 SITL airframe {px4['SYS_AUTOSTART']}",
        "source": {"log": path.name, "px4_git": str(info.get("ver_sw", "")), "airframe": int(px4["SYS_AUTOSTART"]),
                   "vehicle_from": vsrc},
        "px4": px4,
        "vehicle": vehicle,
        "motor": motor,
        "identified": identify(ulog, px4),
    }
    if args.sensors:
        data["sensors"] = args.sensors
    cmd = "python scripts/px4_airframe_from_ulog.py " + " ".join(
        [path.name] + ([f"--vehicle {args.vehicle}"] if args.vehicle else [])
        + ([f"--motor-tau {args.motor_tau}"] if args.motor_tau is not None else [])
        + ([f"--command-delay {args.command_delay}"] if args.command_delay else [])
        + ([f"--sensors {args.sensors}"] if args.sensors else []) + [f"--out {args.out}"])
    text = (f"# PX4 airframe {name}: written by scripts/px4_airframe_from_ulog.py, do not edit by hand.\n"
            f"#   {cmd}\n"
            "# px4: PX4's parameters as logged; vehicle: the simulator's model in the plant's terms\n"
            "# (arm_length = rotor moment arm * sqrt(2), quad X); motor: rotor lag (s), command delay (s)\n"
            "# and linear drag;\n"
            "# identified: measured on the log, for the record; sensors: the simulator's sensor file\n"
            "# (configs/px4_sensors/), when given.\n")
    text += yaml.safe_dump(data, sort_keys=False, default_flow_style=False)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
