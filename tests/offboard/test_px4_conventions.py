"""px4_smc.offboard.px4: PX4's custom_mode union and the nav_state the node logs for it."""

from px4_smc.offboard import px4


def test_custom_mode_round_trip_and_names():
    # px4_custom_mode.h: main in bits 16-23, sub in 24-31; HOLD = AUTO/LOITER = (4 << 16) | (3 << 24)
    assert px4.custom_mode(*px4.MODE_HOLD) == 50593792
    for ms in (px4.MODE_OFFBOARD, px4.MODE_HOLD, px4.MODE_LAND):
        assert px4.split_custom_mode(px4.custom_mode(*ms)) == ms
    assert px4.mode_name(px4.custom_mode(*px4.MODE_LAND)) == "AUTO.LAND"


def test_nav_state_is_px4_navigation_state_numbering():
    # PX4 vehicle_status NAVIGATION_STATE_*: AUTO_LOITER 4, OFFBOARD 14, AUTO_LAND 18, POSCTL 2
    assert px4.nav_state(px4.custom_mode(*px4.MODE_HOLD)) == 4
    assert px4.nav_state(px4.custom_mode(*px4.MODE_OFFBOARD)) == 14
    assert px4.nav_state(px4.custom_mode(*px4.MODE_LAND)) == 18
    assert px4.nav_state(px4.custom_mode(px4.MAIN_POSCTL)) == 2
    assert px4.nav_state(px4.custom_mode(9, 0)) == px4.NAV_STATE_UNKNOWN
