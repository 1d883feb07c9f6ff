"""SET_ATTITUDE_TARGET in OFFBOARD, over real UDP: MAVSDK's offboard_attitude example through mavsdk_server
against `vfc run`, and pymavlink in lockstep (simulated time) for the attitude step, body rates, the
offboard-loss failsafe, refused fields, a wild attitude and SET_ACTUATOR_CONTROL_TARGET (which PX4 main
no longer reads). What PX4 does is in docs/px4-behaviour.md ("Attitude and rate offboard").
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from test_mavsdk import Watch
from test_mavsdk_examples import Run

from ground.study.inner_steps import ATTITUDE_STEP_RAD, RATE_STEP_RADS, step_response
from vfc import config
from vfc.control.reference import NAV_DIVIDER
from vfc.flight_types import AttitudeTarget
from vfc.mavlink import offboard, pymav
from vfc.mavlink.convert import quaternion, thrust_max_n, yaw_enu_to_ned
from vfc.mavlink.testing import LiveSim
from vfc.metrics import BAND
from vfc.runtime.live import POLL_S

ROOT = Path(__file__).resolve().parents[1]
CFG = config.load(ROOT / "configs" / "consistent.toml")
ACCEPTED = 0
# The type_masks MAVSDK's offboard plugin sends (offboard_impl.cpp send_attitude, send_attitude_rate).
MASK_ATTITUDE = 0x07  # body roll, pitch and yaw rates ignored
MASK_RATES = 0x80  # attitude ignored
MAV_CMD_DO_SET_MODE, PX4_OFFBOARD = 176, 6
HOVER_M = 2.5
# From the message leaving the client to the controller: the next link poll, then the next navigator
# step, and time_boot_ms's 1 ms resolution.
LATENCY_S = POLL_S + NAV_DIVIDER * CFG.sim.dt + 0.001


def _thrust_max(sim: LiveSim) -> float:
    p = sim.vehicle.plant.params
    return thrust_max_n(p.b, p.km, p.cv, p.tau_h)


def _hover_thrust(sim: LiveSim, tilt_rad: float = 0.0) -> float:
    """The normalized thrust that holds the height at a tilt."""
    p = sim.vehicle.plant.params
    return p.mass * p.gravity / math.cos(tilt_rad) / _thrust_max(sim)


def _attitude(sim: LiveSim, roll: float, pitch: float, yaw_ned: float, thrust: float, mask=MASK_ATTITUDE):
    """SET_ATTITUDE_TARGET of FRD/NED Euler angles, as MAVSDK's set_attitude makes its quaternion."""
    q = quaternion(roll, pitch, yaw_ned)
    sim.mav.set_attitude_target_send(sim._ms(), 1, 1, mask, q, 0.0, 0.0, 0.0, thrust)


def _rates(sim: LiveSim, p: float, q: float, r: float, thrust: float, mask=MASK_RATES) -> None:
    """SET_ATTITUDE_TARGET of FRD body rates, as MAVSDK's set_attitude_rate sends them."""
    sim.mav.set_attitude_target_send(sim._ms(), 1, 1, mask, (1.0, 0.0, 0.0, 0.0), p, q, r, thrust)


def _offboard(sim: LiveSim) -> Any:
    return sim.command(MAV_CMD_DO_SET_MODE, 1, PX4_OFFBOARD, 0)


def _hover_in_offboard(sim: LiveSim) -> tuple[float, Any]:
    """Take off to HOVER_M (Hold), stream a level attitude at hover thrust, switch to OFFBOARD; returns the
    NED yaw held and the sender that keeps the level stream going."""
    assert sim.command(400, 1).result == ACCEPTED
    assert sim.command(22, math.nan, 0, 0, math.nan, math.nan, math.nan, math.nan).result == ACCEPTED
    sim.until(lambda: abs(sim.vehicle.plant.x[2] - HOVER_M) < 0.05 and sim.vehicle.mode.name == "HOLD", 20.0)
    yaw = yaw_enu_to_ned(sim.vehicle.plant.x[8])
    thrust = _hover_thrust(sim)

    def level() -> None:
        _attitude(sim, 0.0, 0.0, yaw, thrust)

    sim.run(0.5, level)
    assert _offboard(sim).result == ACCEPTED
    sim.run(1.0, level)
    assert sim.vehicle.mode.name == "OFFBOARD"
    return yaw, level


def _samples(msgs: list[Any], field: str, t0: float, t1: float) -> list[tuple[float, float]]:
    """(vehicle time s, value) of every ATTITUDE in msgs with t0 <= time_boot_ms / 1000 < t1."""
    return [(m.time_boot_ms / 1000.0, getattr(m, field)) for m in msgs if t0 <= m.time_boot_ms / 1000.0 < t1]


@pytest.mark.parametrize("controller", ["nftsm", "pid"])
def test_attitude_step_settles_within_the_attitude_loops_settling_time(controller):
    """A 0.3 rad roll step as a SET_ATTITUDE_TARGET quaternion (MAVSDK's mask): from the loop's settling
    time measured on the same controller (ground.study.inner_steps, the 2 % band of vfc.metrics) plus the
    link and navigator latency on, every ATTITUDE roll is within the band for 1 s."""
    cfg = config.with_value(CFG, "CTL_CONTROLLER", controller)
    loop = step_response(cfg, "attitude", ATTITUDE_STEP_RAD)
    assert loop.settling_s is not None and loop.settling_s > 0.0
    with LiveSim(cfg) as sim:
        yaw, _ = _hover_in_offboard(sim)
        thrust = _hover_thrust(sim, ATTITUDE_STEP_RAD)
        sim.clear()
        t0 = sim.t
        sim.run(
            loop.settling_s + LATENCY_S + 1.0, lambda: _attitude(sim, ATTITUDE_STEP_RAD, 0.0, yaw, thrust)
        )
        msgs = sim.take("ATTITUDE")
        settled = _samples(msgs, "roll", t0 + loop.settling_s + LATENCY_S, math.inf)
        early = _samples(msgs, "roll", t0, t0 + 0.5 * loop.settling_s)
        assert len(settled) > 40  # ATTITUDE at 50 Hz
        band = BAND * ATTITUDE_STEP_RAD
        worst = max(abs(r - ATTITUDE_STEP_RAD) for _, r in settled)
        assert worst <= band, f"roll off by {worst:.4f} rad after {loop.settling_s:.3f} s (band {band:.4f})"
        assert min(r for _, r in early) < ATTITUDE_STEP_RAD - band  # it was a step: not there at once
        assert sim.vehicle.ctrl.euler_d[0] == pytest.approx(ATTITUDE_STEP_RAD, abs=1e-6)  # FRD roll = FLU
        assert sim.vehicle.nonfinite_ticks == 0 and sim.vehicle.crashed_at is None


@pytest.mark.parametrize("controller", ["nftsm", "pid"])
def test_body_rates_step_and_frames(controller):
    """pymavlink body rates (MAVSDK's mask 0x80): a 1 rad/s roll-rate step settles within the rate law's
    settling time; then FRD pitch and yaw rates come back as sent in ATTITUDE (FRD) and a zero rate holds
    the attitude reached."""
    cfg = config.with_value(CFG, "CTL_CONTROLLER", controller)
    law = step_response(cfg, "rate", RATE_STEP_RADS)
    assert law.settling_s is not None
    with LiveSim(cfg) as sim:
        _hover_in_offboard(sim)
        thrust = _hover_thrust(sim)
        sim.clear()
        t0 = sim.t
        span = law.settling_s + LATENCY_S
        sim.run(span + 0.2, lambda: _rates(sim, RATE_STEP_RADS, 0.0, 0.0, thrust))
        settled = _samples(sim.take("ATTITUDE"), "rollspeed", t0 + span, math.inf)
        assert len(settled) >= 8
        assert max(abs(p - RATE_STEP_RADS) for _, p in settled) <= BAND * RATE_STEP_RADS
        roll_reached = sim.vehicle.plant.x[6]
        assert roll_reached > 0.1  # it rolled right (FRD roll = FLU roll)
        sim.run(0.5, lambda: _rates(sim, 0.0, 0.0, 0.0, thrust))
        held = sim.vehicle.plant.x[6]
        sim.run(0.5, lambda: _rates(sim, 0.0, 0.0, 0.0, thrust))
        assert abs(sim.vehicle.plant.x[6] - held) < 0.01  # zero rate: the attitude stays
        sim.clear()
        t1 = sim.t
        sim.run(0.3, lambda: _rates(sim, 0.0, 0.4, -0.5, thrust))  # FRD: nose up, yaw left
        last = sim.take("ATTITUDE")[-1]
        assert last.time_boot_ms / 1000.0 > t1 + 0.2
        assert last.pitchspeed == pytest.approx(0.4, abs=0.02) and last.yawspeed == pytest.approx(
            -0.5, abs=0.02
        )
        assert sim.vehicle.nonfinite_ticks == 0 and sim.vehicle.crashed_at is None


def test_rates_with_the_yaw_rate_ignored_keep_the_rate_it_had():
    """Yaw rate bit set (0x84): as PX4's rate controller latches the measured rate for a NaN axis, the yaw
    keeps turning at the rate it had when the setpoint came."""
    with LiveSim(CFG) as sim:
        _hover_in_offboard(sim)
        thrust = _hover_thrust(sim)
        sim.run(0.5, lambda: _rates(sim, 0.0, 0.0, 0.3, thrust))
        r0 = sim.vehicle.plant.x[11]
        assert r0 == pytest.approx(-0.3, abs=0.01)  # FRD 0.3 = FLU -0.3
        _rates(sim, 0.0, 0.0, 5.0, thrust, mask=MASK_RATES | 0x04)  # 5 rad/s, but ignored
        sim.run(0.5)
        assert sim.vehicle.plant.x[11] == pytest.approx(r0, abs=0.01)


def test_thrust_lifts_off_from_the_ground_and_a_low_thrust_lands():
    """Armed in OFFBOARD on attitude setpoints (as MAVSDK's example: thrust 0 first), the motors idle;
    a thrust above LNDMC_LOW_T_THR of the hover thrust lifts off, a low one brings the vehicle down to a
    touchdown, idle again, and COM_DISARM_LAND disarms it."""
    with LiveSim(CFG) as sim:
        yaw = yaw_enu_to_ned(sim.vehicle.plant.x[8])
        sim.run(0.5, lambda: _attitude(sim, 0.0, 0.0, yaw, 0.0))
        assert _offboard(sim).result == ACCEPTED
        assert sim.command(400, 1).result == ACCEPTED
        sim.run(1.0, lambda: _attitude(sim, 0.0, 0.0, yaw, 0.0))
        assert sim.vehicle.motors.name == "IDLE" and sim.vehicle.plant.x[2] < 0.01
        climb = 1.3 * _hover_thrust(sim)
        sim.until(lambda: sim.vehicle.plant.x[2] > 2.0, 5.0, lambda: _attitude(sim, 0.0, 0.0, yaw, climb))
        assert sim.vehicle.motors.name == "FLY" and sim.vehicle.landed.name == "IN_AIR"
        down = 0.2 * _hover_thrust(sim)  # below the low-thrust threshold: falls, lands, touches down
        sim.until(
            lambda: sim.vehicle.landed.name == "ON_GROUND", 10.0, lambda: _attitude(sim, 0, 0, yaw, down)
        )
        assert sim.vehicle.motors.name == "IDLE" and sim.vehicle.crashed_at is None
        sim.until(
            lambda: not sim.vehicle.armed,
            CFG.flight.disarm_land + 1.0,
            lambda: _attitude(sim, 0, 0, yaw, down),
        )


def test_offboard_loss_with_attitude_setpoints_fails_safe():
    """The attitude stream keeps OFFBOARD alive (PX4's offboardCheck counts attitude and body_rate); it
    stops, and COM_OF_LOSS_T later the failsafe takes the vehicle (COM_OBL_RC_ACT), which then holds."""
    with LiveSim(CFG) as sim:
        _hover_in_offboard(sim)
        last = sim.t
        sim.clear()
        loss = CFG.flight.offboard_loss_t
        text = sim.wait("STATUSTEXT", lambda m: "offboard setpoints lost" in m.text, loss + 1.0)
        assert sim.vehicle.mode.name in ("HOLD", "LAND") and text.text.endswith(sim.vehicle.mode.name)
        assert sim.t - last >= loss - 0.02
        assert sim.vehicle.att_sp is None  # the position loop flies again
        sim.run(2.0)
        assert sim.vehicle.crashed_at is None and sim.vehicle.armed
        assert _offboard(sim).result != ACCEPTED  # without a fresh stream OFFBOARD is refused again


@pytest.mark.parametrize(
    ("q", "rates", "thrust", "mask"),
    [
        ((math.nan, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.3, MASK_ATTITUDE),
        ((0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.3, MASK_ATTITUDE),  # not a rotation
        ((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), math.nan, MASK_ATTITUDE),
        ((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 7.0, MASK_ATTITUDE),  # beyond [-1, 1]
        ((1.0, 0.0, 0.0, 0.0), (math.nan, 0.0, 0.0), 0.3, MASK_RATES),
        ((1.0, 0.0, 0.0, 0.0), (0.0, 1e4, 0.0), 0.3, MASK_RATES),  # absurd rate
        ((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, math.inf), 0.3, MASK_RATES),
    ],
)
def test_non_finite_or_absurd_fields_are_refused(q, rates, thrust, mask):
    """Each is ignored whole with a STATUSTEXT; the vehicle keeps flying the last good target, level at its
    height, and no non-finite command reaches the plant."""
    with LiveSim(CFG) as sim:
        _, level = _hover_in_offboard(sim)
        sim.clear()

        def bad() -> None:
            sim.mav.set_attitude_target_send(sim._ms(), 1, 1, mask, q, *rates, thrust)
            level()  # the client's good stream goes on

        text = sim.wait("STATUSTEXT", lambda m: m.text.startswith("Setpoint ignored"), 1.0, each=bad)
        sim.run(0.5, bad)
        x = sim.vehicle.plant.x
        assert abs(x[6]) < 0.01 and abs(x[7]) < 0.01 and abs(x[2] - HOVER_M) < 0.2, text.text
        assert sim.vehicle.mode.name == "OFFBOARD" and sim.vehicle.nonfinite_ticks == 0


def test_wild_attitude_never_flips():
    """A quaternion of 2.5 rad roll and then one of 90 degrees pitch (beyond POS_TILT_MAX; PX4 flies any
    attitude it is given): vfc's Euler-angle attitude loop takes roll and pitch within POS_TILT_MAX, no
    crash, nothing non-finite; back to level it hovers."""
    limit = CFG.position.tilt_max
    with LiveSim(CFG) as sim:
        yaw, level = _hover_in_offboard(sim)
        thrust = _hover_thrust(sim, limit)
        peak = [0.0]

        def watch(send):
            def each() -> None:
                send()
                x = sim.vehicle.plant.x
                peak[0] = max(peak[0], abs(x[6]), abs(x[7]))

            return each

        sim.run(1.0, watch(lambda: _attitude(sim, 2.5, 0.0, yaw, thrust)))
        assert sim.vehicle.ctrl.euler_d[0] == pytest.approx(limit)
        sim.run(1.0, watch(lambda: _attitude(sim, 0.0, 0.5 * math.pi, yaw, thrust)))
        assert abs(sim.vehicle.ctrl.euler_d[1]) == pytest.approx(limit)
        sim.run(2.0, watch(level))
        assert peak[0] <= limit + math.radians(3.0)
        assert sim.vehicle.crashed_at is None and sim.vehicle.armed and sim.vehicle.nonfinite_ticks == 0
        x = sim.vehicle.plant.x  # level again (d_hat_2, wound up while the torques saturated, unwinds slowly)
        assert abs(x[6]) < 0.03 and abs(x[7]) < 0.03 and x[2] > 1.0


def test_set_actuator_control_target_is_ignored_as_px4_main_ignores_it():
    """PX4 removed its SET_ACTUATOR_CONTROL_TARGET handler with actuator_controls (PR 20837): the message
    changes nothing, gets no answer, and does not keep OFFBOARD alive."""
    with LiveSim(CFG) as sim:
        assert sim.command(400, 1).result == ACCEPTED
        assert sim.command(22, math.nan, 0, 0, math.nan, math.nan, math.nan, math.nan).result == ACCEPTED
        sim.until(
            lambda: abs(sim.vehicle.plant.x[2] - HOVER_M) < 0.05 and sim.vehicle.mode.name == "HOLD", 20.0
        )
        sim.run(0.5)
        sim.clear()
        sim.run(1.0, lambda: sim.mav.set_actuator_control_target_send(0, 0, 1, 1, [1.0] * 8))
        assert not sim.take("STATUSTEXT") and not sim.take("COMMAND_ACK")
        assert abs(sim.vehicle.plant.x[2] - HOVER_M) < 0.05 and sim.vehicle.mode.name == "HOLD"
        assert _offboard(sim).result != ACCEPTED


def _msg(mask: int, q=(1.0, 0.0, 0.0, 0.0), rates=(0.0, 0.0, 0.0), thrust=0.5) -> Any:
    return pymav.dialect().MAVLink_set_attitude_target_message(0, 1, 1, mask, q, *rates, thrust)


def test_type_mask_as_px4_reads_it():
    """mavlink_receiver.cpp: the attitude wins when both are given; no attitude and a roll or pitch rate
    ignored asks nothing; THROTTLE_IGNORE is zero thrust; thrust 1 is the maximum collective thrust."""
    t_max = 40.0
    roll = quaternion(0.2, 0.0, 0.0)
    both = offboard.decode_attitude(_msg(0, roll, (3.0, 0.0, 0.0)), t_max)
    assert isinstance(both, AttitudeTarget) and both.rate_body_rads is None
    assert both.euler_rad == pytest.approx((0.2, 0.0, math.pi / 2))  # FRD/NED yaw 0: ENU yaw pi/2
    assert both.thrust_n == pytest.approx(0.5 * t_max)
    assert offboard.decode_attitude(_msg(0x80 | 0x01), t_max) is None
    assert offboard.decode_attitude(_msg(0x80 | 0x02), t_max) is None
    idle = offboard.decode_attitude(_msg(0x07 | 0x40), t_max)
    assert isinstance(idle, AttitudeTarget) and idle.thrust_n == 0.0
    rates = offboard.decode_attitude(_msg(0x80 | 0x04, rates=(0.1, 0.2, 0.3), thrust=1.0), t_max)
    assert isinstance(rates, AttitudeTarget) and rates.euler_rad is None
    assert rates.rate_body_rads == pytest.approx((0.1, -0.2, None)) and rates.thrust_n == t_max
    assert isinstance(offboard.decode_attitude(_msg(0x07 | 0x20), t_max), str)  # no thrust_body field here


@pytest.fixture
def run(tmp_path: Path) -> Iterator[Run]:
    """`vfc run --speed 5` with MAVSDK connected, as tests/test_mavsdk_examples.py runs the examples."""
    r = Run(5.0, tmp_path)
    try:
        yield r
    finally:
        r.close()


def test_mavsdk_offboard_attitude_example(run):
    """offboard_attitude.py: arm, set_attitude(0, 0, 0, 0), offboard.start() (was COMMAND_DENIED), roll 30
    at 60 % thrust for 2 s, roll -30 for 2 s, roll 0 for 2 s, offboard.stop(). With this vehicle 60 % is
    about 3.3 times the hover thrust: it climbs while it rolls, as the example asks."""
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.offboard import Attitude, Offboard
    from mavsdk.plugins.telemetry import FlightMode, Telemetry

    system = run.connect()
    tel, action, ob = Telemetry(system), Action(system), Offboard(system)
    watch = Watch(tel)
    roll: list[float] = []
    tel.subscribe_attitude_euler(lambda a, _u: roll.append(a.roll_deg))
    watch.until("global position and home ok", lambda t: t["health"].is_global_position_ok, 10.0)
    action.arm()
    ob.set_attitude(Attitude(0.0, 0.0, 0.0, 0.0))
    ob.start()
    watch.until("in offboard", lambda t: t["flight_mode"] is FlightMode.OFFBOARD, 5.0)
    for angle in (30.0, -30.0, 0.0):
        ob.set_attitude(Attitude(angle, 0.0, 0.0, 0.6))
        run.sleep(2.0)
        assert roll[-1] == pytest.approx(angle, abs=1.0), f"roll {roll[-1]:.1f} deg, asked {angle}"
        assert watch.last["position"].relative_altitude_m > 1.0  # climbing
    ob.stop()
    watch.until("in hold", lambda t: t["flight_mode"] is FlightMode.HOLD, 5.0)
    assert watch.last["armed"]


def test_gps_loss_keeps_attitude_offboard_flying():
    """PX4's offboard mode requirements follow the setpoint type: attitude setpoints need no position,
    so GPS off (MAV_CMD_INJECT_FAILURE) leaves the vehicle in OFFBOARD on them past EKF2_NOAID_TOUT
    (GPS_LOSS_S); back on position setpoints, which need one, the GPS failsafe lands it."""
    from vfc.vehicle.navigator import GPS_LOSS_S

    with LiveSim(config.with_value(CFG, "SYS_FAILURE_EN", True)) as sim:
        _, level = _hover_in_offboard(sim)
        assert sim.command(420, 4, 1).result == ACCEPTED  # GPS off
        sim.run(GPS_LOSS_S + 1.0, level)
        assert sim.vehicle.mode.name == "OFFBOARD" and sim.vehicle.armed
        assert abs(sim.vehicle.plant.x[2] - HOVER_M) < 0.5 and sim.vehicle.crashed_at is None
        x = sim.vehicle.plant.x
        sim.clear()
        sim.until(lambda: sim.vehicle.mode.name == "LAND", 1.0, lambda: sim.setpoint_ned(x[1], x[0], -x[2]))
        assert any("GPS lost), LAND" in m.text for m in sim.take("STATUSTEXT"))
