"""Manual control over real UDP (pymavlink, lockstep, simulated time), flown the way QGC's virtual
thumbsticks fly PX4: MANUAL_CONTROL at 25 Hz (VirtualJoystick.qml's 40 ms timer) with x = pitch,
y = roll, r = yaw in -1000..1000 and z = throttle 0..1000 (500 centre), a GCS HEARTBEAT at 1 Hz, the
mode picked by MAV_CMD_DO_SET_MODE (custom main mode). Position, Altitude and Stabilized as PX4
defines them, the manual control loss failsafe and the arm gesture. MAVSDK's manual_control example is
tests/test_mavsdk_manual.py."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from vfc import config
from vfc.bus import schema
from vfc.control import manual as law
from vfc.control.position import PositionGains
from vfc.flight_types import Mode
from vfc.mavlink.convert import decode_sticks, px4_custom_mode
from vfc.mavlink.testing import LiveSim

ROOT = Path(__file__).resolve().parents[1]
CFG = config.load(ROOT / "configs" / "consistent.toml")
F = CFG.flight
ACCEPTED, DENIED = 0, 2
DO_SET_MODE, ARM = 176, 400
MAIN = {Mode.POSCTL: 3, Mode.ALTCTL: 2, Mode.STABILIZED: 7}
TILT_MARGIN_RAD = math.radians(5.0)  # the attitude loop's overshoot past the desired tilt limit
HOLD_M = 0.1


class Joystick:
    """QGC's virtual joystick: the stick positions it sends every 40 ms of vehicle time (MANUAL_CONTROL
    x, y, z, r; buttons 0), a GCS HEARTBEAT every second, and the truth it watches (peak tilt)."""

    def __init__(self, sim: LiveSim) -> None:
        self.sim, self.sending = sim, True
        self.x = self.y = self.r = 0
        self.z = 500
        self.last_sent = -math.inf  # vehicle time of the last MANUAL_CONTROL
        self._next = self._next_hb = 0.0
        self.tilt = 0.0

    def set(self, x: int = 0, y: int = 0, z: int = 500, r: int = 0) -> None:
        self.x, self.y, self.z, self.r = x, y, z, r

    def __call__(self) -> None:
        sim, t = self.sim, self.sim.t
        if self.sending and t >= self._next - 1e-9:
            sim.mav.manual_control_send(1, self.x, self.y, self.z, self.r, 0)
            self.last_sent, self._next = t, t + 0.04
        if t >= self._next_hb - 1e-9:
            sim.mav.heartbeat_send(6, 8, 0, 0, 4)  # MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID
            self._next_hb = t + 1.0
        x = sim.vehicle.plant.x
        self.tilt = max(self.tilt, math.acos(max(-1.0, min(1.0, math.cos(x[6]) * math.cos(x[7])))))

    def fly(self, sim_s: float) -> None:
        self.sim.run(sim_s, self)


def _mode(sim: LiveSim, js: Joystick, mode: Mode) -> int:
    """QGC's flight mode menu for PX4: DO_SET_MODE (custom mode enabled, main mode); the ACK result."""
    sim.mav.command_long_send(1, 1, DO_SET_MODE, 0, 1, MAIN[mode], 0, 0, 0, 0, 0)
    return sim.wait("COMMAND_ACK", lambda m: m.command == DO_SET_MODE, 2.0, each=js).result


def _heartbeat_mode(sim: LiveSim, js: Joystick) -> int:
    return sim.wait("HEARTBEAT", lambda m: m.type != 6, 2.0, each=js).custom_mode


def _still(sim: LiveSim) -> bool:
    x = sim.vehicle.plant.x
    return math.hypot(x[3], x[4], x[5]) < 0.02


def _take_off(sim: LiveSim, js: Joystick, mode: Mode = Mode.POSCTL, height_m: float = 5.0) -> None:
    """Select the mode on the ground, arm, throttle up to height_m, centre the sticks, wait until still."""
    js.fly(0.2)
    assert _mode(sim, js, mode) == ACCEPTED
    sim.mav.command_long_send(1, 1, ARM, 0, 1, 0, 0, 0, 0, 0, 0)
    assert sim.wait("COMMAND_ACK", lambda m: m.command == ARM, 2.0, each=js).result == ACCEPTED
    js.set(z=850)
    sim.until(lambda: sim.vehicle.plant.x[2] > height_m, 20.0, js)
    js.set()
    sim.until(lambda: _still(sim), 10.0, js)


def _ned(sim: LiveSim, js: Joystick) -> tuple[float, float, float, float, float, float]:
    sim.take("LOCAL_POSITION_NED")
    m = sim.wait("LOCAL_POSITION_NED", timeout_s=1.0, each=js)
    return m.x, m.y, m.z, m.vx, m.vy, m.vz


def _drift(sim: LiveSim, js: Joystick, sim_s: float) -> tuple[float, float]:
    """Largest horizontal and vertical distance from the start over sim_s, from LOCAL_POSITION_NED."""
    n0, e0, d0, *_ = _ned(sim, js)
    hor = ver = 0.0
    end = sim.t + sim_s
    while sim.t < end:
        n, e, d, *_ = _ned(sim, js)
        hor, ver = max(hor, math.hypot(n - n0, e - e0)), max(ver, abs(d - d0))
    return hor, ver


def test_manual_control_axes_decode_as_px4():
    """handle_message_manual_control: x pitch, y roll, r yaw over 1000; z throttle 0..1000; an axis out
    of its range (INT16_MAX: unused; z below 0) stays centred."""
    s = decode_sticks(1000, -500, 750, 250)
    assert (s.pitch, s.roll, s.throttle, s.yaw) == (1.0, -0.5, 0.75, 0.25)
    s = decode_sticks(32767, 32767, -1000, 32767)
    assert (s.pitch, s.roll, s.throttle, s.yaw) == (0.0, 0.0, 0.5, 0.0)
    assert decode_sticks(0, 0, 0, 0).throttle == 0.0 and decode_sticks(0, 0, 1001, 0).throttle == 0.5


def test_stick_shaping_is_px4s_expo_deadzone():
    """expo_deadzone: zero inside the deadzone, continuous at its edge, odd, +-1 at the ends, the cubic
    share as MPC_*_EXPO says."""
    for e in (0.0, 0.6, 1.0):
        for dz in (0.0, 0.1, 0.5):
            assert law.expo_deadzone(dz * 0.99, e, dz) == 0.0
            assert law.expo_deadzone(dz + 1e-9, e, dz) == pytest.approx(0.0, abs=1e-6)
            assert law.expo_deadzone(1.0, e, dz) == 1.0 and law.expo_deadzone(-1.0, e, dz) == -1.0
            assert law.expo_deadzone(-0.7, e, dz) == -law.expo_deadzone(0.7, e, dz)
    assert law.expo_deadzone(0.5, 0.6, 0.0) == pytest.approx(0.4 * 0.5 + 0.6 * 0.125)
    assert law.expo_deadzone(3.0, 0.6, 0.1) == 1.0  # clipped to the stick's travel


def test_stick_maps_hit_the_parameters_at_full_stick():
    """Full stick: MPC_VEL_MANUAL along the heading, climb MPC_Z_VEL_MAX_UP / descent _DN, the tilt
    limited to MPC_MAN_TILT_MAX in any direction, the thrust MPC_MANTHR_MIN / hover / MPC_THR_MAX."""
    v = law.stick_velocity(1.0, 0.0, 0.3, 10.0, 0.6, 0.1)
    assert v == pytest.approx((10.0 * math.cos(0.3), 10.0 * math.sin(0.3)))
    v = law.stick_velocity(1.0, 1.0, 0.0, 10.0, 0.6, 0.1)  # a corner: unit length
    assert math.hypot(*v) == pytest.approx(10.0) and v[1] < 0.0  # forward (east) and right (south)
    assert law.climb_rate(1.0, 3.0, 1.5, 0.6, 0.1) == 3.0 and law.climb_rate(0.0, 3.0, 1.5, 0.6, 0.1) == -1.5
    assert law.climb_rate(0.52, 3.0, 1.5, 0.6, 0.1) == 0.0  # inside the deadzone: hold
    tilt = math.radians(35.0)
    assert math.hypot(*law.stick_attitude(1.0, 1.0, tilt)) == pytest.approx(tilt)
    assert law.stick_attitude(0.5, -0.4, tilt) == pytest.approx((-0.4 * tilt, 0.5 * tilt))
    assert [law.throttle_thrust(t, 0.08, 0.5, 1.0) for t in (0.0, 0.5, 1.0)] == pytest.approx(
        [0.08, 0.5, 1.0]
    )
    ax, ay = law.stick_tilt_acc(0.0, 1.0, 0.0, tilt, 9.8)
    assert (ax, ay) == pytest.approx((0.0, -9.8 * math.tan(tilt)))  # right of east is south
    assert law.yaw_rate(1.0, 2.0, 0.6, 0.1) == -2.0  # stick right: clockwise, negative about ENU up


def test_altitude_law_at_its_reference_asks_hover_and_no_tilt():
    """At the height reference, still, no stick: the z law and the inversion give T = m g, level."""
    g = PositionGains.from_config(CFG)
    pos, vel = (1.0, 2.0, 5.0, 0.0), (0.0, 0.0, 0.0)
    thrust, roll, pitch, s_z, limited = law.altitude_attitude(
        pos, vel, (5.0, 0.0, 0.0), (0.0, 0.0), 0.4, 0.0, g
    )
    assert thrust == pytest.approx(g.mass * g.gravity) and roll == pitch == s_z == 0.0 and not limited
    thrust, roll, pitch, _, _ = law.altitude_attitude(pos, vel, (5.0, 0.0, 0.0), (0.0, 3.0), 0.0, 0.0, g)
    assert roll < 0.0 and pitch == pytest.approx(0.0, abs=1e-12)  # north of an east heading is left
    assert thrust == pytest.approx(g.mass * math.hypot(3.0, g.gravity))


def test_every_vehicle_mode_has_a_bus_code():
    for mode in Mode:
        assert schema.mode_code(mode) != schema.MODE_UNKNOWN, mode


def test_position_mode_holds_with_centred_sticks_and_flies_at_the_stick_speed():
    """Position: centred sticks hold position and height within 0.1 m; full forward stick reaches
    MPC_VEL_MANUAL along the heading; released, the vehicle stops and holds again; the tilt stays within
    POS_TILT_MAX."""
    with LiveSim(CFG) as sim:
        js = Joystick(sim)
        _take_off(sim, js)
        assert _heartbeat_mode(sim, js) == px4_custom_mode(Mode.POSCTL)
        hor, ver = _drift(sim, js, 10.0)
        assert hor < HOLD_M and ver < HOLD_M, (hor, ver)
        heading = sim.wait("ATTITUDE", timeout_s=1.0, each=js).yaw  # NED, from north clockwise
        js.set(x=1000)
        js.fly(8.0)
        *_, vn, ve, vd = _ned(sim, js)
        assert math.hypot(vn, ve) == pytest.approx(F.man_vel, rel=0.02)
        assert math.atan2(ve, vn) == pytest.approx(heading, abs=0.02) and abs(vd) < 0.1
        js.set()
        sim.until(lambda: _still(sim), 10.0, js)
        hor, ver = _drift(sim, js, 5.0)
        assert hor < HOLD_M and ver < HOLD_M, (hor, ver)
        assert js.tilt <= CFG.position.tilt_max + TILT_MARGIN_RAD
        assert sim.vehicle.crashed_at is None


def test_position_mode_climbs_at_the_throttle_rate_and_turns_at_the_yaw_rate():
    """Full throttle climbs at MPC_Z_VEL_MAX_UP, bottom descends at MPC_Z_VEL_MAX_DN; full yaw stick
    turns clockwise at MPC_MAN_Y_MAX."""
    with LiveSim(CFG) as sim:
        js = Joystick(sim)
        _take_off(sim, js)
        js.set(z=1000)
        js.fly(3.0)
        assert -_ned(sim, js)[5] == pytest.approx(F.climb_speed, rel=0.02)
        js.set(z=0)
        js.fly(3.0)
        assert _ned(sim, js)[5] == pytest.approx(F.descent_speed, rel=0.02)
        js.set(r=1000)
        js.fly(1.0)
        rate = sim.wait("ATTITUDE", timeout_s=1.0, each=js).yawspeed
        assert rate == pytest.approx(math.radians(F.man_yaw_max), rel=0.03)


def test_altitude_mode_holds_the_height_with_centred_throttle_and_tilts_with_the_stick():
    """Altitude: centred throttle holds the height within 0.1 m; half right stick rolls the vehicle
    by atan(0.5 tan MPC_MAN_TILT_MAX) and flies right while the height holds."""
    with LiveSim(CFG) as sim:
        js = Joystick(sim)
        _take_off(sim, js, Mode.ALTCTL)
        assert _heartbeat_mode(sim, js) == px4_custom_mode(Mode.ALTCTL)
        _, ver = _drift(sim, js, 10.0)
        assert ver < HOLD_M, ver
        d0 = _ned(sim, js)[2]
        js.set(y=500)
        js.fly(2.0)
        roll = sim.wait("ATTITUDE", timeout_s=1.0, each=js).roll
        assert roll == pytest.approx(math.atan(0.5 * math.tan(math.radians(F.man_tilt_max))), abs=0.02)
        _, _, d, vn, ve, _ = _ned(sim, js)
        assert abs(d - d0) < HOLD_M
        heading = sim.wait("ATTITUDE", timeout_s=1.0, each=js).yaw
        right = heading + 0.5 * math.pi
        assert vn * math.cos(right) + ve * math.sin(right) > 3.0  # flying to the right
        assert sim.vehicle.crashed_at is None


def test_stabilized_tilt_and_yaw_rate_follow_the_sticks():
    """Stabilized: the attitude follows the sticks (MPC_MAN_TILT_MAX at full stick, MPC_MAN_Y_MAX yaw
    rate), centred throttle is the hover thrust."""
    tilt = math.radians(F.man_tilt_max)
    with LiveSim(CFG) as sim:
        js = Joystick(sim)
        _take_off(sim, js, height_m=10.0)
        assert _mode(sim, js, Mode.STABILIZED) == ACCEPTED
        js.fly(1.0)
        assert abs(_ned(sim, js)[5]) < 0.1  # hover thrust at centre throttle
        js.set(x=500, y=-400)
        js.fly(1.0)
        a = sim.wait("ATTITUDE", timeout_s=1.0, each=js)
        assert a.pitch == pytest.approx(-0.5 * tilt, abs=math.radians(1.0))  # NED: nose down
        assert a.roll == pytest.approx(-0.4 * tilt, abs=math.radians(1.0))
        js.set(r=500)
        js.fly(1.0)
        a = sim.wait("ATTITUDE", timeout_s=1.0, each=js)
        assert a.yawspeed == pytest.approx(0.5 * math.radians(F.man_yaw_max), rel=0.05)
        assert abs(a.roll) < math.radians(1.0) and abs(a.pitch) < math.radians(1.0)


@pytest.mark.parametrize("mode", [Mode.POSCTL, Mode.ALTCTL, Mode.STABILIZED])
def test_full_sticks_never_flip(mode):
    """Every stick to a corner and back, in each manual mode: no crash, the tilt within the mode's
    limit (POS_TILT_MAX in Position, MPC_MAN_TILT_MAX in Altitude and Stabilized) plus the margin."""
    limit = CFG.position.tilt_max if mode is Mode.POSCTL else math.radians(F.man_tilt_max)
    with LiveSim(CFG) as sim:
        js = Joystick(sim)
        _take_off(sim, js, height_m=15.0)
        assert _mode(sim, js, mode) == ACCEPTED
        js.tilt = 0.0
        span = 1.0 if mode is Mode.STABILIZED else 3.0  # Stabilized holds no height: keep it short
        for x, y, z, r in ((1000, 1000, 1000, 1000), (-1000, -1000, 500, -1000), (1000, -1000, 0, 0)):
            js.set(x, y, z, r)
            js.fly(span)
            js.set()
            js.fly(1.0)
        assert sim.vehicle.crashed_at is None and sim.vehicle.armed
        assert js.tilt <= limit + TILT_MARGIN_RAD, math.degrees(js.tilt)


def test_manual_control_loss_holds_after_com_rc_loss_t_then_returns():
    """PX4's failsafe: MANUAL_CONTROL stops in Position mode; after COM_RC_LOSS_T the vehicle holds, after
    COM_FAIL_ACT_T more it returns (NAV_RCL_ACT); sticks back, the pilot takes Position again."""
    with LiveSim(CFG) as sim:
        js = Joystick(sim)
        _take_off(sim, js)
        js.sending = False
        text = sim.wait("STATUSTEXT", lambda m: "manual control lost" in m.text, 2.0, each=js)
        t_hold = sim.t
        assert "HOLD" in text.text
        lost_after = t_hold - js.last_sent
        assert F.rc_loss_t <= lost_after <= F.rc_loss_t + CHUNK_TOLERANCE_S, lost_after
        assert _heartbeat_mode(sim, js) == px4_custom_mode(Mode.HOLD)
        text = sim.wait("STATUSTEXT", lambda m: "manual control lost" in m.text, 10.0, each=js)
        assert "RTL" in text.text
        assert sim.t - t_hold == pytest.approx(F.fail_act_t, abs=CHUNK_TOLERANCE_S)
        assert _heartbeat_mode(sim, js) == px4_custom_mode(Mode.RTL)
        assert _mode(sim, js, Mode.POSCTL) == DENIED  # no manual control input
        js.sending = True
        js.fly(0.2)
        assert _mode(sim, js, Mode.POSCTL) == ACCEPTED


CHUNK_TOLERANCE_S = 0.05  # the harness drains every 20 ms, the navigator decides every 4 ms


def test_manual_modes_need_manual_input_and_the_stick_gesture_arms_and_disarms():
    """Without MANUAL_CONTROL: a manual mode is taken disarmed (as PX4) but arming is refused, and it is
    refused armed. With it: throttle down, yaw full right for COM_RC_ARM_HYST arms (PX4 does this for a
    MAVLink source too), yaw full left disarms; in Hold the gesture is refused."""
    with LiveSim(CFG) as sim:
        js = Joystick(sim)
        js.sending = False
        js.fly(0.2)
        assert _mode(sim, js, Mode.POSCTL) == ACCEPTED
        assert sim.command(ARM, 1).result == DENIED
        js.sending = True
        js.set(z=0, r=1000)
        js.fly(0.9 * F.arm_hyst / 1000.0)
        assert not sim.vehicle.armed
        sim.wait("HEARTBEAT", lambda m: m.type != 6 and m.base_mode & 128, 1.0, each=js)
        js.set(z=0, r=-1000)
        sim.wait("HEARTBEAT", lambda m: m.type != 6 and not m.base_mode & 128, 2.0, each=js)
        js.set(z=0)
        assert sim.command(176, 1, 4, 3).result == ACCEPTED  # Hold
        js.set(z=0, r=1000)
        sim.wait("STATUSTEXT", lambda m: "switch to manual mode first" in m.text, 2.0, each=js)
        assert not sim.vehicle.armed
        js.set(z=0)
        sim.command(ARM, 1)
        js.fly(1.0)
        assert sim.vehicle.armed
        js.sending = False
        js.fly(1.0)
        assert _mode(sim, js, Mode.POSCTL) == DENIED  # armed: needs a fresh input


def test_input_back_during_the_hold_delay_returns_to_position_mode():
    """PX4's user intention: the sticks come back before COM_FAIL_ACT_T runs out: Position again."""
    with LiveSim(CFG) as sim:
        js = Joystick(sim)
        _take_off(sim, js)
        js.sending = False
        sim.wait("STATUSTEXT", lambda m: "manual control lost, HOLD" in m.text, 2.0, each=js)
        js.fly(1.0)
        js.sending = True
        sim.wait("STATUSTEXT", lambda m: "back to POSCTL" in m.text, 1.0, each=js)
        js.fly(F.fail_act_t)
        assert sim.vehicle.mode is Mode.POSCTL and _heartbeat_mode(sim, js) == px4_custom_mode(Mode.POSCTL)


@pytest.mark.parametrize(
    ("changes", "mode", "then"),
    [
        ({}, Mode.HOLD, Mode.RTL),  # COM_RCL_EXCEPT 0: Hold loses the sticks too, and returns
        ({"COM_RCL_EXCEPT": 2}, Mode.HOLD, Mode.HOLD),  # bit 1: Hold (and Takeoff) excepted
        ({"NAV_RCL_ACT": "off"}, Mode.POSCTL, Mode.POSCTL),  # off: centred sticks, it holds
        ({"NAV_RCL_ACT": "land", "COM_FAIL_ACT_T": 0.0}, Mode.POSCTL, Mode.LAND),  # no delay: Land
    ],
)
def test_manual_control_loss_follows_com_rcl_except_nav_rcl_act_and_com_fail_act_t(changes, mode, then):
    cfg = CFG
    for name, value in changes.items():
        cfg = config.with_value(cfg, name, value)
    with LiveSim(cfg) as sim:
        js = Joystick(sim)
        _take_off(sim, js)
        if mode is Mode.HOLD:
            assert sim.command(DO_SET_MODE, 1, 4, 3).result == ACCEPTED
        js.sending = False
        js.fly(F.rc_loss_t + cfg.flight.fail_act_t + 0.5)
        assert sim.vehicle.mode is then
        if then is Mode.POSCTL:
            hor, ver = _drift(sim, js, 3.0)
            assert hor < HOLD_M and ver < HOLD_M


def test_manual_control_for_another_system_is_ignored():
    with LiveSim(CFG) as sim:
        sim.mav.manual_control_send(2, 0, 0, 500, 0, 0)  # target system 2
        sim.run(0.1)
        assert not sim.vehicle.manual_ok()
        sim.mav.manual_control_send(0, 0, 0, 500, 0, 0)  # 0: every system
        sim.run(0.1)
        assert sim.vehicle.manual_ok()


INJECT_FAILURE, GPS_UNIT, FAILURE_OFF = 420, 4, 1
FAILING = config.with_value(CFG, "SYS_FAILURE_EN", True)


def _gps_off(sim: LiveSim, js: Joystick) -> None:
    """MAVSDK's Failure.inject(SENSOR_GPS, OFF): MAV_CMD_INJECT_FAILURE (unit 4, type 1)."""
    sim.mav.command_long_send(1, 1, INJECT_FAILURE, 0, GPS_UNIT, FAILURE_OFF, 0, 0, 0, 0, 0)
    assert sim.wait("COMMAND_ACK", lambda m: m.command == INJECT_FAILURE, 2.0, each=js).result == ACCEPTED


@pytest.mark.parametrize(
    ("mode", "after"),
    [(Mode.POSCTL, Mode.ALTCTL), (Mode.ALTCTL, Mode.ALTCTL), (Mode.STABILIZED, Mode.STABILIZED)],
)
def test_gps_loss_in_flight_follows_px4s_mode_requirements(mode, after):
    """GPS off in flight: EKF2_NOAID_TOUT later (GPS_LOSS_S) Position, which needs a position, falls
    back to Altitude with a STATUSTEXT (PX4's mode fallback); Altitude and Stabilized need none and fly
    on. None of them lands."""
    from vfc.vehicle.navigator import GPS_LOSS_S

    with LiveSim(FAILING) as sim:
        js = Joystick(sim)
        _take_off(sim, js)  # (in Position: Stabilized arms at low throttle only)
        assert _mode(sim, js, mode) == ACCEPTED
        _gps_off(sim, js)
        sim.clear()
        js.fly(GPS_LOSS_S + 1.0)
        texts = [m.text for m in sim.take("STATUSTEXT")]
        assert sim.vehicle.mode is after and sim.vehicle.armed and sim.vehicle.crashed_at is None
        assert any("GPS lost), ALTCTL" in t for t in texts) == (mode is not after), texts
        assert _heartbeat_mode(sim, js) == px4_custom_mode(after)
        assert sim.vehicle.plant.x[2] > 3.0  # still flying at about the height it had


def test_arming_without_gps_is_refused_only_in_a_mode_that_needs_a_position():
    """PX4 arms without GPS in Stabilized and Altitude, not in Position (COM_ARM_WO_GPS's behaviour)."""
    with LiveSim(FAILING) as sim:
        js = Joystick(sim)
        js.fly(0.2)
        _gps_off(sim, js)
        for mode, ok in ((Mode.POSCTL, False), (Mode.STABILIZED, True)):
            assert _mode(sim, js, mode) == ACCEPTED
            js.set(z=0)  # throttle low, as a pilot arms
            sim.mav.command_long_send(1, 1, ARM, 0, 1, 0, 0, 0, 0, 0, 0)
            ack = sim.wait("COMMAND_ACK", lambda m: m.command == ARM, 2.0, each=js)
            assert (ack.result == ACCEPTED) == ok, mode
        assert sim.vehicle.armed
