"""MAV_CMD_DO_ORBIT over UDP: the orbit PX4's FlightTaskOrbit flies, as MAVSDK's do_orbit example and
QGC's Orbit guided action command it, judged from the vehicle's telemetry in simulated time.

pymavlink clients on a lockstep LiveSim (the vehicle's clock: time_boot_ms), and MAVSDK 4's native binding
against `vfc run` for the example (its pauses in vehicle time, as tests/test_mavsdk_examples.py).
"""

from __future__ import annotations

import math
import struct
import threading
from pathlib import Path
from typing import Any

import pytest
from mavsdk.plugins.action import Action, OrbitYawBehavior
from mavsdk.plugins.telemetry import FlightMode, Telemetry
from test_mavsdk import Watch
from test_mavsdk_examples import _healthy, _home, _metres, run  # noqa: F401 (run: the fixture)

from vfc import config
from vfc.choices import OrbitYaw
from vfc.mavlink import pymav
from vfc.mavlink.testing import LiveSim
from vfc.mavlink.wire import encoder
from vfc.vehicle.flight_modes.orbit import Circle, circle_yaw, closest_on_circle, orbit_speed

CFG = config.load(Path(__file__).resolve().parents[1] / "configs" / "consistent.toml")
NAN = math.nan
DO_ORBIT, DO_SET_MODE, NAV_TAKEOFF, ARM = 34, 176, 22, 400
ACCEPTED, DENIED = 0, 2
FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT = 0, 3
CENTER, INITIAL, UNCONTROLLED, TANGENT, UNCHANGED = 0, 1, 2, 3, 5  # ORBIT_YAW_BEHAVIOUR
POSCTL, SUB_ORBIT = 3, 1  # PX4 custom main / sub mode of NAVIGATION_STATE_ORBIT
ORBIT_BASE_MODE = 1 | 8 | 16 | 64 | 128  # custom, guided, stabilize, manual input; armed
HOLD_WORD = 4 << 16 | 3 << 24


def _f32(x: float) -> float:
    """x as a float32 (COMMAND_LONG's params: latitude to about 0.4 m)."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def _flying(s: LiveSim) -> None:
    """Arm, take off (MIS_TAKEOFF_ALT), and wait for Hold."""
    assert s.command(ARM, 1).result == ACCEPTED
    assert s.command(NAV_TAKEOFF, NAN, 0, 0, NAN, NAN, NAN, NAN).result == ACCEPTED
    s.wait("HEARTBEAT", lambda m: m.custom_mode == HOLD_WORD, 20.0)


def _orbit_int(
    s: LiveSim,
    p: tuple[float, float, float, float],
    north_m: float,
    east_m: float,
    amsl: float,
    frame: int = FRAME_GLOBAL,
) -> Any:
    """COMMAND_INT DO_ORBIT about (north_m, east_m) from home; its COMMAND_ACK."""
    lat, lon = s.ap.geo.e7(east_m, north_m)
    s.take("COMMAND_ACK")
    s.mav.command_int_send(s.ap.sysid, 1, frame, DO_ORBIT, 0, 0, *p, lat, lon, amsl)
    return s.wait("COMMAND_ACK", lambda m: m.command == DO_ORBIT)


def _orbit_long(s: LiveSim, *p: float) -> Any:
    s.take("COMMAND_ACK")
    return s.command(DO_ORBIT, *p)


def _track(s: LiveSim, sim_s: float) -> list[tuple[float, float, float, float, float, float]]:
    """(t, north, east, down, v_north, v_east) of every LOCAL_POSITION_NED over sim_s of vehicle time."""
    s.take("LOCAL_POSITION_NED")
    s.run(sim_s)
    return [(m.time_boot_ms * 1e-3, m.x, m.y, m.z, m.vx, m.vy) for m in s.take("LOCAL_POSITION_NED")]


def _on_circle_from(track: list, c_ne: tuple[float, float], r: float, tol: float, down: float) -> list:
    """The samples from the first one within tol of the circle and 0.1 m of its height (the approach
    over) on."""
    for i, (_, n, e, d, *_rest) in enumerate(track):
        if abs(math.hypot(n - c_ne[0], e - c_ne[1]) - r) < tol and abs(d - down) < 0.1:
            return track[i:]
    raise AssertionError("never reached the circle")


def _texts(s: LiveSim) -> list[str]:
    """The STATUSTEXTs that came with the last answer (waiting for one if none has arrived yet)."""
    got = s.take("STATUSTEXT")
    return [m.text for m in got] if got else [s.wait("STATUSTEXT").text]


def _yaw_error(s: LiveSim, want: float) -> float:
    """|ATTITUDE yaw - want| (NED, rad) at the next ATTITUDE."""
    return abs(math.remainder(s.wait("ATTITUDE").yaw - want, 2.0 * math.pi))


def _clockwise(track: list, c_ne: tuple[float, float]) -> float:
    """Mean (r x v) up: negative counter-clockwise, positive clockwise seen from above (NED: r x v down)."""
    z = [(n - c_ne[0]) * ve - (e - c_ne[1]) * vn for _, n, e, _, vn, ve in track]
    return sum(z) / len(z)


@pytest.mark.parametrize("controller", ["nftsm", "pid"])
def test_orbit_of_10m_at_2mps_holds_its_radius_clockwise(controller):
    """DO_ORBIT (COMMAND_LONG) 10 m at 2 m/s, front to centre, 20 m north, 10 m up: the vehicle reaches the
    circle and from then on keeps its radius within 0.2 m at 2 m/s clockwise (positive radius), nose to the
    centre; HEARTBEAT says POSCTL/ORBIT with PX4's base flags; ORBIT_EXECUTION_STATUS (2 Hz) the circle.
    Both controllers (the paper's NFTSM cascade, the PID baseline) fly it."""
    with LiveSim(config.with_value(CFG, "CTL_CONTROLLER", controller)) as s:
        _flying(s)
        geo = s.ap.geo
        lat, lon = (_f32(d) for d in geo.to_global(0.0, 20.0))  # what COMMAND_LONG carries
        e_c, n_c = geo.to_local(lat, lon)  # the centre sent, 20 m north to within 0.4 m
        c = (n_c, e_c)
        t0 = s.t
        ack = _orbit_long(s, 10.0, 2.0, CENTER, NAN, lat, lon, geo.alt0 + 10.0)
        assert ack.result == ACCEPTED
        track = _track(s, 60.0)
        on = _on_circle_from(track, c, 10.0, 0.05, -10.0)
        assert on[0][0] - t0 < 15.0  # the approach: 10 m north and 7.5 m up
        radial = [abs(math.hypot(n - c[0], e - c[1]) - 10.0) for _, n, e, *_ in on]
        assert max(radial) < 0.2
        assert max(abs(d + 10.0) for _, _, _, d, _, _ in on) < 0.2
        ramped = [p for p in on if p[0] > on[0][0] + 3.0]
        assert all(abs(math.hypot(vn, ve) - 2.0) < 0.1 for *_, vn, ve in ramped)
        assert _clockwise(on, c) > 19.0  # r v = 20 m^2/s, clockwise
        swept = 2.0 * (ramped[-1][0] - ramped[0][0]) / 10.0
        assert swept > 2.0 * math.pi * 1.2  # more than a lap at 0.2 rad/s
        hb = s.wait("HEARTBEAT")
        assert (hb.custom_mode >> 16 & 0xFF, hb.custom_mode >> 24 & 0xFF) == (POSCTL, SUB_ORBIT)
        assert hb.base_mode == ORBIT_BASE_MODE
        pos = s.wait("LOCAL_POSITION_NED")
        assert _yaw_error(s, math.atan2(c[1] - pos.y, c[0] - pos.x)) < 0.05  # the bearing to the centre
        s.take("ORBIT_EXECUTION_STATUS")
        s.run(10.0)
        status = s.take("ORBIT_EXECUTION_STATUS")
        assert 19 <= len(status) <= 21  # 2 Hz
        o = status[-1]
        assert (o.radius, o.frame) == (10.0, 0)
        assert abs(o.x - lat * 1e7) < 1.0 and abs(o.y - lon * 1e7) < 1.0
        assert o.z == pytest.approx(geo.alt0 + 10.0)
        msg = s.ap.telemetry.build(360)  # the lean encoder frames it as pymavlink does
        ref = pymav.dialect().MAVLink(None, srcSystem=1, srcComponent=1)
        ref.seq = 9
        assert encoder(type(msg)).frame(msg, 9, 1, 1) == bytes(msg.pack(ref))


def test_direction_is_the_sign_of_radius_times_speed():
    """Negative radius: counter-clockwise; positive radius with a negative speed: PX4 multiplies the two,
    counter-clockwise too; ORBIT_EXECUTION_STATUS's radius is signed by the direction flown."""
    for p1, p2 in ((-10.0, 2.0), (10.0, -2.0)):
        with LiveSim(CFG) as s:
            _flying(s)
            ack = _orbit_int(s, (p1, p2, CENTER, NAN), 20.0, 0.0, s.ap.geo.alt0 + 10.0)
            assert ack.result == ACCEPTED
            on = _on_circle_from(_track(s, 25.0), (20.0, 0.0), 10.0, 0.05, -10.0)
            assert max(abs(math.hypot(n - 20.0, e) - 10.0) for _, n, e, *_ in on) < 0.2
            assert _clockwise(on[60:], (20.0, 0.0)) < -19.0
            assert s.wait("ORBIT_EXECUTION_STATUS").radius == -10.0


def test_nan_parameters_keep_px4s_defaults_and_the_speed_is_limited():
    """All NaN (FlightTaskOrbit::activate): a 1 m circle at 1 m/s clockwise about where the vehicle is.
    Then a speed alone (NaN radius and centre: kept) of 3 m/s on 1 m: PX4 lowers it to sqrt(2 m/s^2 r)."""
    with LiveSim(CFG) as s:
        _flying(s)
        n0, e0, d0 = s.local_ned()
        assert _orbit_long(s, NAN, NAN, NAN, NAN, NAN, NAN, NAN).result == ACCEPTED
        o = s.wait("ORBIT_EXECUTION_STATUS")
        lat0, lon0 = s.ap.geo.e7(e0, n0)
        assert o.radius == 1.0 and o.frame == 0
        assert abs(o.x - lat0) <= 2 and abs(o.y - lon0) <= 2  # degE7 (1 cm)
        assert o.z == pytest.approx(s.ap.geo.alt0 - d0, abs=0.01)
        on = _on_circle_from(_track(s, 20.0), (n0, e0), 1.0, 0.02, d0)
        late = [p for p in on if p[0] > on[0][0] + 3.0]
        assert max(abs(math.hypot(n - n0, e - e0) - 1.0) for _, n, e, *_ in late) < 0.05
        assert all(abs(math.hypot(vn, ve) - 1.0) < 0.05 for *_, vn, ve in late)
        assert _clockwise(late, (n0, e0)) > 0.9
        assert _orbit_long(s, NAN, 3.0, NAN, NAN, NAN, NAN, NAN).result == ACCEPTED
        track = _track(s, 10.0)
        late = [p for p in track if p[0] > track[0][0] + 4.0]
        assert all(abs(math.hypot(vn, ve) - math.sqrt(2.0)) < 0.05 for *_, vn, ve in late)
        assert max(abs(math.hypot(n - n0, e - e0) - 1.0) for _, n, e, *_ in late) < 0.05
        assert s.wait("ORBIT_EXECUTION_STATUS").radius == 1.0


def test_yaw_unchanged_takes_mc_orbit_yaw_mod_before_orbiting():
    """param3 ORBIT_YAW_BEHAVIOUR_UNCHANGED before orbiting: MC_ORBIT_YAW_MOD (here tangent): the nose
    along the (clockwise) circle; once orbiting, UNCHANGED keeps what it flies."""
    cfg = config.with_value(CFG, "MC_ORBIT_YAW_MOD", "tangent")
    with LiveSim(cfg) as s:
        _flying(s)
        assert _orbit_int(s, (10.0, 2.0, UNCHANGED, NAN), 20.0, 0.0, s.ap.geo.alt0 + 5.0).result == ACCEPTED
        for _ in range(2):
            s.run(20.0)
            pos = s.wait("LOCAL_POSITION_NED")
            assert _yaw_error(s, math.atan2(pos.vy, pos.vx)) < 0.05
            ack = _orbit_int(s, (10.0, 2.0, UNCHANGED, NAN), 20.0, 0.0, s.ap.geo.alt0 + 5.0)
            assert ack.result == ACCEPTED


def test_qgc_orbit_guided_action():
    """QGC's Vehicle::guidedModeOrbit: COMMAND_INT, MAV_FRAME_GLOBAL, radius signed by the map circle's
    rotation, NaN speed, ORBIT_YAW_BEHAVIOUR_UNCHANGED, NaN param4, the centre in degE7, home AMSL + the
    slider's height. It flies PX4's default speed (1 m/s) about the centre; QGC's map circle reads
    ORBIT_EXECUTION_STATUS (|radius|, clockwise = radius > 0, centre) and its orbit ends when a new mode
    is chosen (the status stops)."""
    with LiveSim(CFG) as s:
        _flying(s)
        home_amsl = s.ap.geo.alt0
        ack = _orbit_int(s, (-15.0, NAN, UNCHANGED, NAN), 0.0, 30.0, home_amsl + 8.0)
        assert ack.result == ACCEPTED
        hb = s.wait("HEARTBEAT")
        assert hb.custom_mode == POSCTL << 16 | SUB_ORBIT << 24
        on = _on_circle_from(_track(s, 40.0), (0.0, 30.0), 15.0, 0.05, -8.0)
        assert max(abs(math.hypot(n, e - 30.0) - 15.0) for _, n, e, *_ in on) < 0.2
        assert _clockwise(on[60:], (0.0, 30.0)) < -14.0  # 1 m/s at 15 m, counter-clockwise
        o = s.wait("ORBIT_EXECUTION_STATUS")
        lat, lon = s.ap.geo.e7(30.0, 0.0)
        assert (abs(o.radius), o.radius > 0, o.x, o.y) == (15.0, False, lat, lon)
        pos = s.wait("LOCAL_POSITION_NED")  # MC_ORBIT_YAW_MOD's default: the nose to the centre
        assert _yaw_error(s, math.atan2(30.0 - pos.y, 0.0 - pos.x)) < 0.05
        s.mav.set_mode_send(s.ap.sysid, 1 | 128, HOLD_WORD)  # QGC's flight mode menu: Hold
        s.wait("HEARTBEAT", lambda m: m.custom_mode == HOLD_WORD, 3.0)
        s.take("ORBIT_EXECUTION_STATUS")
        s.run(3.0)
        assert s.take("ORBIT_EXECUTION_STATUS") == []


def test_refusals_leave_the_vehicle_as_it_was():
    """On the ground, a radius outside [1, MC_ORBIT_RAD_MAX], a circle leaving the geofence (GF_MAX_HOR_DIST
    30 m) and an infinite parameter are DENIED with a STATUSTEXT; DO_SET_MODE POSCTL/ORBIT never selects
    the orbit (PX4's Commander reads it as Position); an orbit inside the fence is taken."""
    cfg = config.with_value(CFG, "GF_MAX_HOR_DIST", 30.0)
    with LiveSim(cfg) as s:
        amsl = s.ap.geo.alt0 + 5.0
        assert _orbit_int(s, (10.0, 2.0, CENTER, NAN), 10.0, 0.0, amsl).result == DENIED  # not flying
        _flying(s)
        for p, north, why in (
            ((0.5, 2.0, CENTER, NAN), 10.0, "Orbit radius limit exceeded"),
            ((1001.0, 2.0, CENTER, NAN), 10.0, "Orbit radius limit exceeded"),
            ((10.0, 2.0, CENTER, NAN), 25.0, "Orbit denied: circle outside the geofence"),
            ((10.0, math.inf, CENTER, NAN), 10.0, "Orbit denied: infinite parameter"),
        ):
            s.take("STATUSTEXT")
            assert _orbit_int(s, p, north, 0.0, amsl).result == DENIED
            assert any(why in text for text in _texts(s))
        assert s.command(DO_SET_MODE, 1, POSCTL, SUB_ORBIT).result == DENIED
        s.run(1.0)
        assert s.wait("HEARTBEAT").custom_mode == HOLD_WORD
        assert _orbit_int(s, (10.0, 2.0, CENTER, NAN), 15.0, 0.0, amsl).result == ACCEPTED
        s.run(1.0)
        assert s.wait("ORBIT_EXECUTION_STATUS").radius == 10.0
        # Orbiting: a circle leaving the fence is refused and the vehicle keeps its circle.
        assert _orbit_int(s, (20.0, 2.0, CENTER, NAN), 15.0, 0.0, amsl).result == DENIED
        assert s.wait("ORBIT_EXECUTION_STATUS").radius == 10.0


@pytest.mark.parametrize("run", [5.0], indirect=True)
def test_mavsdk_do_orbit_example(run):  # noqa: F811 (the fixture)
    """do_orbit.py: arm, takeoff, 10 s, do_orbit(10 m, 2 m/s, HOLD_FRONT_TO_CIRCLE_CENTER, its centre about
    55 m north-west of home, 10 m above home AMSL), 60 s, return_to_launch. The command is ACCEPTED (it was
    UNSUPPORTED), the vehicle circles within 0.2 m of 10 m once there, MAVSDK shows PX4's orbit as POSCTL,
    and then it returns."""
    system = run.connect()
    tel, action = Telemetry(system), Action(system)
    watch = Watch(tel)
    _healthy(watch)
    home = _home(tel)
    watch.until("a position", lambda t: t["position"] is not None, 5.0)
    orbit_height = watch.last["position"].absolute_altitude_m + 10.0
    action.arm()
    action.takeoff()
    run.sleep(10.0)
    lat, lon = 47.398036222362471, 8.5450146439425509
    samples: list[tuple[float, float, float]] = []
    lock = threading.Lock()

    def put(p: Any, _u: Any) -> None:
        with lock:
            samples.append((p.latitude_deg, p.longitude_deg, p.absolute_altitude_m))

    action.do_orbit(10.0, 2.0, OrbitYawBehavior.HOLD_FRONT_TO_CIRCLE_CENTER, lat, lon, orbit_height)
    tel.subscribe_position(put)
    watch.until(
        "PX4's orbit, shown by MAVSDK as Position", lambda t: t["flight_mode"] is FlightMode.POSCTL, 5.0
    )
    run.sleep(60.0)
    with lock:
        got = list(samples)
    c = _metres(home.latitude_deg, home.longitude_deg, lat, lon)
    track = [(0.0, *_metres(home.latitude_deg, home.longitude_deg, la, lo), -alt, 0.0, 0.0)
             for la, lo, alt in got]  # fmt: skip
    on = _on_circle_from(track, c, 10.0, 0.05, -orbit_height)
    assert len(on) > 0.5 * len(track)
    assert max(abs(math.hypot(n - c[0], e - c[1]) - 10.0) for _, n, e, *_ in on) < 0.2
    assert max(abs(-d - orbit_height) for _, _, _, d, _, _ in on) < 0.2
    action.return_to_launch()
    watch.until("Return", lambda t: t["flight_mode"] is FlightMode.RETURN_TO_LAUNCH, 5.0)


def test_speed_limits_and_yaw_laws():
    """_sanitizeParams: within +-MPC_XY_VEL_MAX, then v^2 < a r (sign kept); the yaw laws' directions:
    front to the centre, and TANGENT along the circle's clockwise velocity (ENU: clockwise is -z)."""
    assert orbit_speed(10.0, 2.0, 12.0, 2.0) == 2.0
    assert orbit_speed(10.0, -20.0, 12.0, 2.0) == pytest.approx(-math.sqrt(20.0))
    assert orbit_speed(100.0, 20.0, 12.0, 2.0) == 12.0
    assert orbit_speed(1.0, 1.0, 12.0, 0.5) == pytest.approx(math.sqrt(0.5))  # MPC_ACC_HOR 0.5
    c = Circle((5.0, 5.0, 3.0), 2.0, 1.0, True, OrbitYaw.CENTER)
    p = (7.0, 5.0, 3.0)  # east of the centre
    assert abs(math.remainder(circle_yaw(c, p, 0.3, 0.4) - math.pi, 2 * math.pi)) < 1e-12  # west
    cw = Circle(c.center_enu_m, 2.0, 1.0, True, OrbitYaw.TANGENT)
    assert circle_yaw(cw, p, 0.3, 0.4) == pytest.approx(-math.pi / 2)  # clockwise east of centre: south
    ccw = Circle(c.center_enu_m, 2.0, -1.0, False, OrbitYaw.TANGENT)
    assert circle_yaw(ccw, p, 0.3, 0.4) == pytest.approx(math.pi / 2)
    assert circle_yaw(Circle(c.center_enu_m, 2.0, 1.0, True, OrbitYaw.INITIAL), p, 0.3, 0.4) == 0.3
    assert circle_yaw(Circle(c.center_enu_m, 2.0, 1.0, True, OrbitYaw.UNCONTROLLED), p, 0.3, 0.4) == 0.4
    assert closest_on_circle(c.center_enu_m, 2.0, (9.0, 5.0, 0.0), 0.0) == (7.0, 5.0, 3.0)
    assert closest_on_circle(c.center_enu_m, 2.0, (5.0, 5.0, 3.0), 0.0) == (3.0, 5.0, 3.0)  # backs out west


RC_CONTROLLED = 4  # ORBIT_YAW_BEHAVIOUR_RC_CONTROLLED


class Sticks:
    """A manual control source, as QGC's virtual joystick: MANUAL_CONTROL every 40 ms of vehicle time
    (x pitch, y roll, r yaw in -1000..1000, z throttle 0..1000), to pass as `each` to every run and wait
    (a source that stops is a manual control loss: PX4's failsafe)."""

    def __init__(self, s: LiveSim) -> None:
        self.s, self.next = s, s.t
        self.set()

    def set(self, x: int = 0, y: int = 0, z: int = 500, r: int = 0) -> None:
        self.xyzr = (x, y, z, r)

    def __call__(self) -> None:
        if self.s.t >= self.next - 1e-9:
            self.s.mav.manual_control_send(1, *self.xyzr, 0)
            self.next = self.s.t + 0.04


def test_sticks_adjust_radius_speed_height_and_rc_yaw_as_px4():
    """FlightTaskOrbit::_adjustParametersByStick with a joystick streaming: full pitch forward for 1 s
    shrinks the radius by MPC_XY_CRUISE x 1 s, full roll right for 0.5 s lowers PX4's signed speed by
    MPC_ACC_HOR x 0.5 s; once circling, in RC_CONTROLLED the yaw stick turns the nose and throttle up
    climbs the circle at MPC_Z_VEL_MAX_UP; centred sticks change nothing, and the vehicle follows the
    circle it is told."""
    f = CFG.flight
    with LiveSim(CFG) as s:
        _flying(s)
        js = Sticks(s)
        ack = _orbit_int(s, (15.0, 2.0, RC_CONTROLLED, NAN), 20.0, 0.0, s.ap.geo.alt0 + 10.0)
        assert ack.result == ACCEPTED
        s.take("LOCAL_POSITION_NED")
        s.run(25.0, js)
        track = [(m.time_boot_ms * 1e-3, m.x, m.y, m.z, m.vx, m.vy) for m in s.take("LOCAL_POSITION_NED")]
        _on_circle_from(track, (20.0, 0.0), 15.0, 0.05, -10.0)
        s.take("ORBIT_EXECUTION_STATUS")
        o = s.wait("ORBIT_EXECUTION_STATUS", each=js)  # centred sticks: nothing changed
        assert (o.radius, o.z) == (15.0, pytest.approx(s.ap.geo.alt0 + 10.0))
        js.set(x=1000)
        s.run(1.0, js)
        js.set()
        s.take("ORBIT_EXECUTION_STATUS")
        r1 = s.wait("ORBIT_EXECUTION_STATUS", each=js).radius
        assert r1 == pytest.approx(15.0 - f.cruise_speed, abs=0.05)
        js.set(y=1000)
        s.run(0.5, js)
        js.set()
        speed = 2.0 - f.acc_hor * 0.5
        s.take("LOCAL_POSITION_NED")
        s.run(8.0, js)
        late = [(m.x, m.y, m.vx, m.vy) for m in s.take("LOCAL_POSITION_NED")][200:]
        assert all(abs(math.hypot(n - 20.0, e) - r1) < 0.2 for n, e, _, _ in late)
        assert all(abs(math.hypot(vn, ve) - speed) < 0.1 for _, _, vn, ve in late)
        heading = s.wait("ATTITUDE", each=js).yaw
        js.set(r=1000)  # yaw stick right: the nose turns clockwise (NED yaw grows)
        s.run(0.5, js)
        js.set()
        s.run(2.0, js)
        turned = math.remainder(s.wait("ATTITUDE", each=js).yaw - heading, 2.0 * math.pi)
        assert turned > 0.5, turned
        d0 = s.local_ned()[2]
        js.set(z=1000)
        s.run(2.0, js)
        js.set()
        s.run(3.0, js)
        climbed = d0 - s.local_ned()[2]
        assert 2.0 * f.climb_speed - 1.5 < climbed < 2.0 * f.climb_speed + 0.5, climbed
        s.take("ORBIT_EXECUTION_STATUS")
        o = s.wait("ORBIT_EXECUTION_STATUS", each=js)
        assert o.z == pytest.approx(s.ap.geo.alt0 + 10.0 + climbed, abs=0.3)
        assert s.vehicle.crashed_at is None and s.vehicle.mode.name == "ORBIT"
