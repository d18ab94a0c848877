"""Produce tests/logs/golden/px4_real_flight_small.json from the real PX4 log.

Run once (and only again if the log or pyulog's reading of it changes)::

    .venv/bin/python tests/logs/make_golden.py

The facts are read with pyulog directly, *not* with px4_smc.logs, so that
test_real_log.py checks our reader against an independent reading.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

from pyulog import ULog

LOG = Path(__file__).resolve().parents[2].parent / "shared" / "ulog" / "px4_real_flight_small.ulg"
OUT = Path(__file__).parent / "golden" / "px4_real_flight_small.json"

# Topics the Flight is built from, and the sample indices recorded for each.
SAMPLES = {
    "vehicle_local_position": ([0, 1, 100, 317, 635], ["x", "y", "z", "vx", "vy", "vz"]),
    "vehicle_attitude": ([0, 649, 1297], ["q[0]", "q[1]", "q[2]", "q[3]"]),
    "vehicle_attitude_setpoint": (
        [0, 32, 64],
        ["q_d[0]", "q_d[1]", "q_d[2]", "q_d[3]", "roll_body", "pitch_body", "yaw_body",
         "thrust_body[0]", "thrust_body[1]", "thrust_body[2]"],
    ),
    "vehicle_rates_setpoint": (
        [0, 159, 318],
        ["roll", "pitch", "yaw", "thrust_body[0]", "thrust_body[1]", "thrust_body[2]"],
    ),
    "sensor_combined": (
        [0, 1297],
        ["gyro_rad[0]", "gyro_rad[1]", "gyro_rad[2]",
         "accelerometer_m_s2[0]", "accelerometer_m_s2[1]", "accelerometer_m_s2[2]"],
    ),
}
PARAMS = ["MC_ROLL_P", "MC_PITCH_P", "MC_YAW_P", "MPC_XY_P", "MPC_Z_P", "SYS_AUTOSTART", "COM_DISARM_LAND"]
INFO = ["sys_name", "ver_hw", "ver_sw", "ver_sw_branch", "ver_sw_release", "sys_os_name"]


def _value(v):
    """JSON-exact Python value of a numpy scalar (float32 -> the same double)."""
    return v.item() if hasattr(v, "item") else v


def main() -> int:
    raw = LOG.read_bytes()
    ulog = ULog(str(LOG))
    start = int(ulog.start_timestamp)
    data = {(d.name, int(d.multi_id)): d for d in ulog.data_list}

    golden: dict = {
        "file": LOG.name,
        "size_bytes": len(raw),
        "sha256": hashlib.sha256(raw).hexdigest(),
        "file_version": int(ulog._file_version),
        "start_timestamp_us": start,
        "pyulog_last_timestamp_us": int(ulog.last_timestamp),
        "file_corruption": bool(ulog.file_corruption),
        "info": {k: _value(ulog.msg_info_dict[k]) for k in INFO if k in ulog.msg_info_dict},
        "n_parameters": len(ulog.initial_parameters),
        "parameters": {k: _value(ulog.initial_parameters[k]) for k in PARAMS if k in ulog.initial_parameters},
        "formats": sorted(ulog.message_formats),
        "topics": [
            [d.name, int(d.multi_id), len(d.data["timestamp"]),
             int(d.data["timestamp"][0]), int(d.data["timestamp"][-1])]
            for d in ulog.data_list
        ],
        "logged_messages": [
            [int(m.timestamp), int(m.log_level), m.log_level_str(), m.message]
            for m in ulog.logged_messages
        ],
        "samples": {},
    }
    for name, (indices, fields) in SAMPLES.items():
        d = data[(name, 0)].data
        golden["samples"][name] = {
            "timestamp": [int(d["timestamp"][i]) for i in indices],
            "index": indices,
            **{f: [_value(d[f][i]) for i in indices] for f in fields},
        }
    for mid in (0, 1):
        d = data[("actuator_outputs", mid)].data
        idx = [0, len(d["timestamp"]) - 1]
        golden["samples"][f"actuator_outputs/{mid}"] = {
            "timestamp": [int(d["timestamp"][i]) for i in idx],
            "index": idx,
            "noutputs": [_value(d["noutputs"][i]) for i in idx],
            **{f"output[{k}]": [_value(d[f"output[{k}]"][i]) for i in idx] for k in range(16)},
        }
    vs = data[("vehicle_status", 0)].data
    golden["vehicle_status"] = {
        "timestamp": [int(v) for v in vs["timestamp"]],
        "arming_state": [int(v) for v in vs["arming_state"]],
        "nav_state": [int(v) for v in vs["nav_state"]],
    }
    # Span of the samples of the topics a Flight is built from.
    flight_topics = {
        "vehicle_local_position", "vehicle_attitude", "vehicle_attitude_setpoint",
        "vehicle_rates_setpoint", "actuator_outputs", "sensor_combined", "vehicle_status",
    }
    last = max(int(d.data["timestamp"][-1]) for (n, _), d in data.items() if n in flight_topics)
    golden["flight_last_timestamp_us"] = last
    golden["flight_duration_s"] = (last - start) * 1e-6

    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(golden, indent=1, sort_keys=False) + "\n")
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
