import asyncio
import time

import pytest
from pymavlink.dialects.v20 import common as mavlink

from px4_smc.link import command_long, heartbeat_loop, set_message_interval, wait_heartbeat

ARM = mavlink.MAV_CMD_COMPONENT_ARM_DISARM


def ack_on(vehicle, copies, *, result=mavlink.MAV_RESULT_ACCEPTED, before=()):
    """Make ``vehicle`` ACK the ``copies``-th COMMAND_LONG it gets (never if 0).

    Returns the list of received COMMAND_LONGs.  ``before`` lists extra ACKs
    (e.g. for other commands) sent ahead of the real one.
    """
    seen = []

    def on_command(cmd):
        seen.append(cmd)
        if len(seen) == copies:
            for extra in before:
                vehicle.send(extra)
            vehicle.send(vehicle.mav.command_ack_encode(cmd.command, result, 0, 0, 245, 190))

    vehicle.add_listener(on_command, "COMMAND_LONG")
    return seen


def test_command_long_acked_on_third_copy(run, udp_pair):
    async def main():
        async with udp_pair() as (vehicle, node):
            noise = [
                vehicle.mav.command_ack_encode(ARM + 1, mavlink.MAV_RESULT_DENIED),  # other command
                vehicle.mav.command_ack_encode(ARM, mavlink.MAV_RESULT_DENIED, 0, 0, 99, 1),  # someone else's
            ]
            seen = ack_on(vehicle, 3, before=noise)
            t0 = time.perf_counter()
            ack = await command_long(node, (1, 1), ARM, [1.0])
            elapsed = time.perf_counter() - t0
            assert ack is not None and ack.command == ARM and ack.result == mavlink.MAV_RESULT_ACCEPTED
            assert [c.confirmation for c in seen] == [0, 1, 2]
            assert all(c.param1 == 1.0 and c.param7 == 0.0 for c in seen)
            assert all((c.target_system, c.target_component) == (1, 1) for c in seen)
            assert 0.95 <= elapsed < 1.3, elapsed
            return elapsed

    run(main())


def test_command_long_never_acked(run, udp_pair):
    async def main():
        async with udp_pair() as (vehicle, node):
            seen = ack_on(vehicle, 0)
            t0 = time.perf_counter()
            ack = await command_long(node, (1, 1), ARM, [1.0])
            elapsed = time.perf_counter() - t0
            assert ack is None
            assert len(seen) == 4
            assert 1.95 <= elapsed < 2.4, elapsed
            assert not node._handlers.get("COMMAND_ACK")  # cleaned up

    run(main(), timeout=5.0)


def test_command_long_in_progress(run, udp_pair):
    async def main():
        async with udp_pair() as (vehicle, node):
            seen = []

            def on_command(cmd):
                seen.append(cmd)

                async def work():
                    for pct in (10, 60):
                        vehicle.send(vehicle.mav.command_ack_encode(cmd.command, mavlink.MAV_RESULT_IN_PROGRESS, pct))
                        await asyncio.sleep(0.1)
                    vehicle.send(vehicle.mav.command_ack_encode(cmd.command, mavlink.MAV_RESULT_ACCEPTED, 100))

                asyncio.get_running_loop().create_task(work())

            vehicle.add_listener(on_command, "COMMAND_LONG")
            ack = await command_long(node, (1, 0), mavlink.MAV_CMD_PREFLIGHT_CALIBRATION, timeout=0.15)
            assert ack.result == mavlink.MAV_RESULT_ACCEPTED and ack.progress == 100
            assert len(seen) == 1  # no resend once the vehicle said it is working on it

    run(main())


def test_set_message_interval(run, udp_pair):
    async def main():
        async with udp_pair() as (vehicle, node):
            seen = []

            def ack_every(cmd):
                seen.append(cmd)
                vehicle.send(vehicle.mav.command_ack_encode(cmd.command, mavlink.MAV_RESULT_ACCEPTED))

            vehicle.add_listener(ack_every, "COMMAND_LONG")
            ack = await set_message_interval(node, (1, 1), "ATTITUDE_QUATERNION", 100.0)
            assert ack.command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL == 511
            assert ack.result == mavlink.MAV_RESULT_ACCEPTED
            await set_message_interval(node, (1, 1), mavlink.MAVLINK_MSG_ID_HIGHRES_IMU, 0)
            await set_message_interval(node, (1, 1), mavlink.MAVLINK_MSG_ID_HIGHRES_IMU, None)
            assert [(c.command, c.param1, c.param2) for c in seen] == [
                (511, mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION, 10_000.0),
                (511, mavlink.MAVLINK_MSG_ID_HIGHRES_IMU, -1.0),  # 0 Hz: stop the stream
                (511, mavlink.MAVLINK_MSG_ID_HIGHRES_IMU, 0.0),  # None: default rate
            ]
            with pytest.raises(ValueError):
                await set_message_interval(node, (1, 1), "NO_SUCH_MESSAGE", 1.0)
            with pytest.raises(ValueError):
                await set_message_interval(node, (1, 1), 31, -5.0)

    run(main())


def test_wait_heartbeat_and_heartbeat_loop(run, udp_pair):
    async def main():
        async with udp_pair() as (vehicle, node):
            with pytest.raises(TimeoutError):
                await wait_heartbeat(node, timeout=0.1)

            beats = vehicle.subscribe("HEARTBEAT")
            task = asyncio.create_task(heartbeat_loop(node, period=0.02))
            first = await wait_heartbeat(vehicle, timeout=1.0, from_system=245)
            assert first.type == mavlink.MAV_TYPE_ONBOARD_CONTROLLER
            with pytest.raises(TimeoutError):
                await wait_heartbeat(vehicle, timeout=0.1, from_system=3)
            await asyncio.sleep(0.2)
            task.cancel()
            n = beats.qsize()
            assert 9 <= n <= 16, n

            armed = {"mode": mavlink.MAV_MODE_FLAG_SAFETY_ARMED}
            task = asyncio.create_task(
                heartbeat_loop(
                    vehicle,
                    period=0.02,
                    factory=lambda: vehicle.mav.heartbeat_encode(2, 12, armed["mode"], 0, 4),
                )
            )
            hb = await wait_heartbeat(node, timeout=1.0, from_system=1, from_component=1)
            assert hb.base_mode == mavlink.MAV_MODE_FLAG_SAFETY_ARMED
            vehicle.close()
            await asyncio.wait_for(task, 1.0)  # the loop ends with its link

    run(main())
