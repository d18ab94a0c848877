"""Issue 9, security: MAVLink 2 signing end to end, source filtering, loopback by default.

Node (px4_smc.offboard) and fake vehicle (sitl.FakeVehicle), in-process on loopback free ports, and the
CLI flags (``--signing-key FILE``, ``--control-from``, ``--allow-remote``) through subprocesses.
"""

from __future__ import annotations

import asyncio
import dataclasses
import os
import socket
import subprocess
import sys
import time

import pytest
from pymavlink.dialects.v20 import common as mav
from rb_helpers import run_async

import sitl.vehicle  # noqa: F401  (our own package: an import error is a failure, not a skip)

from px4_smc.cli import main as cli_main  # noqa: E402
from px4_smc.config import load_config  # noqa: E402
from px4_smc.gains import gain_path, load_gains  # noqa: E402
from px4_smc.link import SigningConfig, load_signing_key, non_loopback_bind, open_connection, parse_url  # noqa: E402
from px4_smc.offboard import NodeConfig, OffboardNode, SafetyLimits, build_position_law, load_profile  # noqa: E402
from px4_smc.offboard import px4  # noqa: E402
from px4_smc.offboard.node import FLYING  # noqa: E402
from px4_smc.scenarios import load_scenario  # noqa: E402
from sitl import FakeVehicle  # noqa: E402

CFG = load_config()
PROFILE = load_profile("paper")
KEY = bytes(range(32))
OTHER = bytes(range(1, 33))


def _node(url, duration=2.0, **kw):
    law = build_position_law("smc", load_gains(gain_path("smc", "paper")), CFG, PROFILE)
    sc = dataclasses.replace(load_scenario("step"), duration=duration)
    nc = NodeConfig(**{"url": url, "land": False, "connect_timeout_s": 5.0, "lockstep_answer": True, **kw})
    return OffboardNode(nc, sc, PROFILE, SafetyLimits(), law)


async def _intruder(port, *, signing=None, sysid=245, compid=190, n=20):
    """Send n x (ARM, DO_SET_MODE LAND, SET_ATTITUDE_TARGET full thrust, PARAM_SET) to the vehicle."""
    c = await open_connection(f"udpout://127.0.0.1:{port}", source_system=sysid, source_component=compid,
                              signing=signing)
    m = c.mav
    for i in range(n):
        c.send(m.command_long_encode(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0.0, 21196.0, 0, 0, 0, 0, 0))
        c.send(m.command_long_encode(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, 1.0, *map(float, px4.MODE_LAND), 0, 0, 0, 0))
        c.send(m.set_attitude_target_encode(10**9 + i, 1, 1, px4.ATTITUDE_TYPE_MASK, [1.0, 0, 0, 0], 0, 0, 0, 1.0))
        c.send(m.param_set_encode(1, 1, b"COM_OF_LOSS_T", 99.0, mav.MAV_PARAM_TYPE_REAL32))
        await asyncio.sleep(0.005)
    await asyncio.sleep(0.05)
    c.close()


def test_signed_flight_completes_and_unsigned_or_forged_control_is_rejected_and_counted():
    sig = SigningConfig(KEY)

    async def main():
        v = await FakeVehicle(CFG, urls=["udpin://127.0.0.1:0"], speed="lockstep", lockstep_period=0.01,
                              signing=sig).start()
        port = v.local_addresses[0][1]
        link = next(iter(v.conns.values()))
        try:
            node = _node(f"udpout://127.0.0.1:{port}", duration=60.0, signing=sig)
            task = asyncio.create_task(node.run())
            while node.phase != FLYING:
                await asyncio.sleep(0.01)
            before = (v.core.commands_acted, v.core.mode, v.core.armed)
            await _intruder(port)  # unsigned
            await _intruder(port, signing=SigningConfig(OTHER))  # signed with the wrong key
            after = (v.core.commands_acted, v.core.mode, v.core.armed)
            assert node.phase == FLYING
            node.stop("test done")
            r = await asyncio.wait_for(task, 30)
            return r, link.stats.as_dict(), before, after
        finally:
            await v.stop()

    r, vs, before, after = run_async(main(), timeout=60)
    assert r.reason == "test done" and r.record.t, r.reason
    assert before == after  # nothing the intruders sent was acted on
    assert vs["rx_unsigned_rejected"] >= 4 * 20 and vs["rx_bad_signature"] >= 4 * 20, vs
    assert r.stats["link"]["rx_unsigned_rejected"] == 0 and r.stats["link"]["rx_bad_signature"] == 0


def test_signed_node_rejects_an_unsigned_vehicle():
    async def main():
        v = await FakeVehicle(CFG, urls=["udpin://127.0.0.1:0"], speed="lockstep").start()
        node = _node(f"udpout://127.0.0.1:{v.local_addresses[0][1]}", signing=SigningConfig(KEY),
                     connect_timeout_s=1.5)
        try:
            with pytest.raises(TimeoutError):
                await node.run()
            return node._conn.stats.as_dict(), v.core.setpoints_received, v.core.commands_acted
        finally:
            await v.stop()

    stats, sps, cmds = run_async(main())
    assert stats["rx_unsigned_rejected"] >= 1 and stats["rx_ok"] == 0  # heartbeats arrived, none accepted
    assert sps == 0 or cmds == 0


def test_node_ignores_telemetry_from_another_system():
    """An impostor (system 7) streams absurd positions at the node's port; the node flies on the real ones."""
    async def main():
        v = await FakeVehicle(CFG, urls=["udpin://127.0.0.1:0"], speed="lockstep", lockstep_period=0.01).start()
        try:
            node = _node(f"udpout://127.0.0.1:{v.local_addresses[0][1]}", duration=60.0)
            task = asyncio.create_task(node.run())
            while node.phase != FLYING:
                await asyncio.sleep(0.01)
            imp = await open_connection(f"udpout://127.0.0.1:{node._conn.local_address[1]}", source_system=7,
                                        source_component=1)
            for i in range(200):
                imp.send(imp.mav.local_position_ned_encode(10**8 + i, 40.0, -40.0, 0.5, 30.0, 0.0, 0.0))
                imp.send(imp.mav.heartbeat_encode(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, 0, 0, 0))
                await asyncio.sleep(0.002)
            imp.close()
            assert node.phase == FLYING
            node.stop("test done")
            return await asyncio.wait_for(task, 30)
        finally:
            await v.stop()

    r = run_async(main(), timeout=60)
    assert r.reason == "test done", r.reason
    assert r.stats["link"]["rx_rejected_source"] >= 400
    a = r.record.arrays()
    assert abs(a["position"][:, 0]).max() < 1.0  # the step's x is 0 for the first 15 s; 40 m never seen


def test_vehicle_control_from_drops_other_ids_and_counts_them():
    async def main():
        v = await FakeVehicle(CFG, urls=["udpin://127.0.0.1:0"], speed="lockstep", lockstep_period=0.01,
                              control_from=[(245, 190)]).start()
        port = v.local_addresses[0][1]
        try:
            node = _node(f"udpout://127.0.0.1:{port}", duration=60.0)
            task = asyncio.create_task(node.run())
            while node.phase != FLYING:
                await asyncio.sleep(0.01)
            before = (v.core.commands_acted, v.core.mode, v.core.armed, v.core.params["COM_OF_LOSS_T"])
            await _intruder(port, sysid=255, compid=190, n=10)  # a ground station not on the list
            after = (v.core.commands_acted, v.core.mode, v.core.armed, v.core.params["COM_OF_LOSS_T"])
            assert node.phase == FLYING
            node.stop("test done")
            return await asyncio.wait_for(task, 30), v.rejected_control, before, after
        finally:
            await v.stop()

    r, rejected, before, after = run_async(main(), timeout=60)
    assert r.reason == "test done" and len(r.record.t) > 50  # the listed node (245/190) flew
    assert before == after
    assert rejected == 40


# ----------------------------------------------------------------------------- CLI
def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_cli_signing_key_from_file_on_both_ends(tmp_path):
    key = tmp_path / "mav.key"
    key.write_text(KEY.hex() + "\n")
    key.chmod(0o600)
    assert load_signing_key(key) == KEY
    port = _free_udp_port()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    fv = subprocess.Popen([sys.executable, "-m", "px4_smc.cli", "fake-vehicle", "--mavlink",
                           f"udpin://127.0.0.1:{port}", "--speed", "2", "--signing-key", str(key)],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        assert "fake vehicle up" in fv.stdout.readline()
        fly = subprocess.run([sys.executable, "-m", "px4_smc.cli", "fly", "--connect", f"udpout://127.0.0.1:{port}",
                              "--vehicle", "paper", "--duration", "2", "--no-land", "--json",
                              "--signing-key", str(key)], capture_output=True, text=True, timeout=60, env=env)
        assert fly.returncode == 0, fly.stderr
        assert KEY.hex() not in fly.stdout + fly.stderr
    finally:
        fv.terminate()
        fv.wait(10)


def test_cli_refuses_binding_beyond_loopback_without_the_flag(capsys):
    assert cli_main(["fake-vehicle", "--mavlink", "udpin://0.0.0.0:0", "--duration", "0.01"]) == 2
    assert "--allow-remote" in capsys.readouterr().err
    assert cli_main(["fake-vehicle", "--mavlink", "udpout://10.1.2.3:14540?bind=0.0.0.0:0", "--duration", "0"]) == 2
    assert cli_main(["fly", "--connect", "udpin://0.0.0.0:14540"]) == 2
    assert cli_main(["fly", "--connect", "udp://:14540"]) == 2  # MAVSDK's form: all interfaces
    assert "--allow-remote" in capsys.readouterr().err
    for url in ("udpin://127.0.0.1:1", "udpin://:1", "tcpin://localhost:1", "udpout://127.0.0.1:1",
                "udpout://10.1.2.3:14540", "udpin://[::1]:1"):
        assert non_loopback_bind(parse_url(url)) is None, url
    for url in ("udpin://0.0.0.0:1", "tcpin://0.0.0.0:1", "udpin://[::]:1", "udpin://myhost:1",
                "udpout://127.0.0.1:1?bind=0.0.0.0:0"):
        assert non_loopback_bind(parse_url(url)) is not None, url


def test_defaults_are_loopback():
    from sitl.vehicle import DEFAULT_URLS

    assert all(non_loopback_bind(parse_url(u)) is None for u in DEFAULT_URLS)
    assert non_loopback_bind(parse_url(NodeConfig().url)) is None


def test_cli_signing_key_errors_are_one_line(tmp_path, capsys):
    bad = tmp_path / "k"
    bad.write_text("not a key")
    assert cli_main(["fake-vehicle", "--signing-key", str(bad), "--duration", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) <= 2 and "32 raw bytes or 64 hex" in err[-1] and "not a key" not in err[-1]
    assert cli_main(["fly", "--signing-key", str(tmp_path / "missing")]) == 2
    _ = time  # noqa: F841
