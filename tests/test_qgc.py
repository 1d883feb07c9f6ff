"""QGroundControl's PX4 flows, message for message, against `vfc run --speed 1` over UDP.

Each test sends what QGC's PX4 plugin sends (src/FirmwarePlugin/PX4/PX4FirmwarePlugin.cc, FirmwarePlugin.cc,
Vehicle.cc, PlanManager.cc, StandardModes.cc): as system 255 component 190 with a GCS HEARTBEAT every
second; modes by the SET_MODE message (base_mode = HEARTBEAT's with CUSTOM_MODE_ENABLED), judged from the
next HEARTBEATs (three tries of 1.3 s); arming once, judged within 1.5 s; guided actions as COMMAND_LONG or
COMMAND_INT with QGC's exact parameters. It then asserts what the vehicle does, judged in simulated time
(the vehicle's time_boot_ms); the wall-clock limits are only a generous backstop that fails, never skips.
"""

from __future__ import annotations

import math
import subprocess
import sys
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from vfc import config
from vfc.mavlink import pymav
from vfc.mavlink.testing import listen

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "consistent.toml"
CFG = config.load(CONFIG)
GCS = (255, 190)  # QGC's system id and MAV_COMP_ID_MISSIONPLANNER
NAN = math.nan
ACCEPTED, DENIED = 0, 2
SAFETY_ARMED, CUSTOM_MODE_ENABLED = 128, 1
# PX4 custom_mode (px4_custom_mode.h: main << 16 | sub << 24), as QGC's PX4CustomMode
TAKEOFF, HOLD, MISSION, RTL, LAND = (4 << 16 | s << 24 for s in (2, 3, 4, 5, 6))
OFFBOARD = 6 << 16
ORBIT = 3 << 16 | 1 << 24  # POSCTL, sub mode ORBIT
ALTCTL, POSCTL, STABILIZED = 2 << 16, 3 << 16, 7 << 16
ON_GROUND, IN_AIR = 1, 2  # MAV_LANDED_STATE
NAV_WAYPOINT, NAV_TAKEOFF, DO_REPOSITION, DO_CHANGE_SPEED, ARM_DISARM = 16, 22, 192, 178, 400
REPOSITION_CHANGE_MODE = 1  # MAV_DO_REPOSITION_FLAGS_CHANGE_MODE
FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT = 0, 3
EARTH_R_M = 6378137.0


def _offset(lat: float, lon: float, north_m: float, east_m: float) -> tuple[float, float]:
    """Degrees north_m, east_m from (lat, lon) (a local tangent plane, as QGeoCoordinate nearby)."""
    dlat = math.degrees(north_m / EARTH_R_M)
    dlon = math.degrees(east_m / (EARTH_R_M * math.cos(math.radians(lat))))
    return lat + dlat, lon + dlon


class Qgc:
    """A ground station speaking as QGC does, with the vehicle's latest telemetry and its simulated time."""

    def __init__(self, conn: Any) -> None:
        self.conn = conn
        self.mav = self.conn.mav
        self.last: dict[str, Any] = {}
        self.box: deque[Any] = deque(maxlen=20000)
        self.t = 0.0  # the vehicle's time, s (ATTITUDE and GLOBAL_POSITION_INT time_boot_ms)
        self.t_of: dict[str, float] = {}  # vehicle time at which each STATUSTEXT text last arrived
        self._hb_wall = 0.0

    def close(self) -> None:
        self.conn.close()

    def pump(self) -> None:
        """Read what has arrived (up to 20 ms of wall time) and send QGC's 1 Hz HEARTBEAT."""
        now = time.monotonic()
        if now - self._hb_wall >= 1.0 and "HEARTBEAT" in self.last:
            self.mav.heartbeat_send(6, 8, 0, 0, 4)  # MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, ACTIVE
            self._hb_wall = now
        end = now + 0.02
        while time.monotonic() < end:
            m = self.conn.recv_match(blocking=True, timeout=0.005)
            if m is None:
                continue
            kind = m.get_type()
            if kind == "BAD_DATA" or (m.get_srcSystem() != 1 and not kind.startswith("UNKNOWN_")):
                continue  # (pymavlink leaves the header of a message it cannot decode at 0)
            self.last[kind] = m
            if kind in ("ATTITUDE", "GLOBAL_POSITION_INT"):
                self.t = max(self.t, m.time_boot_ms * 1e-3)
            if kind == "STATUSTEXT":
                self.t_of[m.text] = self.t
            self.box.append(m)

    def until(self, what: str, pred: Callable[[], bool], sim_s: float) -> float:
        """Pump until pred() holds; the vehicle time then. Fails after sim_s of the vehicle's time."""
        self.pump()
        deadline = self.t + sim_s
        wall = time.monotonic() + 3.0 * sim_s + 20.0
        while True:
            try:
                if pred():
                    return self.t
            except KeyError:  # a message not received yet
                pass
            if self.t >= deadline or time.monotonic() > wall:
                last = {k: str(self.last.get(k)) for k in ("HEARTBEAT", "GLOBAL_POSITION_INT")}
                pytest.fail(f"{what}: not within {sim_s} s of vehicle time (t={self.t:.2f}); {last}")
            self.pump()

    def take(self, kind: str, cond: Callable[[Any], bool] = lambda m: True) -> Any:
        """The first received message of a kind meeting cond (removed), or None."""
        for i, m in enumerate(self.box):
            if m.get_type() == kind and cond(m):
                del self.box[i]
                return m
        return None

    def expect(self, kind: str, cond: Callable[[Any], bool] = lambda m: True, sim_s: float = 2.0) -> Any:
        got: list[Any] = []
        self.until(f"a {kind}", lambda: got.append(self.take(kind, cond)) or got[-1] is not None, sim_s)
        return got[-1]

    # ---- the vehicle as QGC sees it -----------------------------------------------------------------
    def mode(self) -> int:
        return self.last["HEARTBEAT"].custom_mode

    def armed(self) -> bool:
        return bool(self.last["HEARTBEAT"].base_mode & SAFETY_ARMED)

    def rel_alt(self) -> float:
        return self.last["GLOBAL_POSITION_INT"].relative_alt * 1e-3

    def amsl(self) -> float:
        return self.last["GLOBAL_POSITION_INT"].alt * 1e-3

    def ned(self) -> tuple[float, float, float]:
        p = self.last["LOCAL_POSITION_NED"]
        return p.x, p.y, p.z

    def landed(self) -> int:
        return self.last["EXTENDED_SYS_STATE"].landed_state

    def heading_deg(self) -> float:
        return self.last["GLOBAL_POSITION_INT"].hdg * 1e-2

    # ---- what QGC sends -----------------------------------------------------------------------------
    def command_long(self, cmd: int, *p: float) -> int:
        """Vehicle::sendMavCommand: COMMAND_LONG to component 1; the COMMAND_ACK's result."""
        self.take("COMMAND_ACK", lambda m: m.command == cmd)
        self.mav.command_long_send(1, 1, cmd, 0, *p, *([0.0] * (7 - len(p))))
        return self.expect("COMMAND_ACK", lambda m: m.command == cmd).result

    def command_int(
        self, cmd: int, frame: int, p: tuple[float, ...], lat: float, lon: float, z: float
    ) -> int:
        """Vehicle::sendMavCommandInt: COMMAND_INT, lat/lon in degE7."""
        self.take("COMMAND_ACK", lambda m: m.command == cmd)
        self.mav.command_int_send(1, 1, frame, cmd, 0, 0, *p, round(lat * 1e7), round(lon * 1e7), z)
        return self.expect("COMMAND_ACK", lambda m: m.command == cmd).result

    def set_flight_mode(self, custom_mode: int) -> None:
        """FirmwarePlugin::_setFlightModeAndValidate: SET_MODE up to three times, 1.3 s each, until a
        HEARTBEAT shows the mode (no ACK exists for SET_MODE)."""
        self.until("a HEARTBEAT", lambda: "HEARTBEAT" in self.last, 3.0)
        for _ in range(3):
            base = (self.last["HEARTBEAT"].base_mode & ~CUSTOM_MODE_ENABLED) | CUSTOM_MODE_ENABLED
            self.mav.set_mode_send(1, base, custom_mode)
            deadline = time.monotonic() + 1.3
            while time.monotonic() < deadline:
                self.pump()
                if self.mode() == custom_mode:
                    return
        pytest.fail(f"HEARTBEAT never showed custom_mode {custom_mode:#x} (it shows {self.mode():#x})")

    def arm(self) -> None:
        """FirmwarePlugin::_armVehicleAndValidate: ARM_DISARM(1) once, armed within 1.5 s."""
        self.take("COMMAND_ACK", lambda m: m.command == ARM_DISARM)
        self.mav.command_long_send(1, 1, ARM_DISARM, 0, 1.0, 0, 0, 0, 0, 0, 0)
        deadline = time.monotonic() + 1.5
        while time.monotonic() < deadline and not self.armed():
            self.pump()
        assert self.armed(), "vehicle not armed within 1.5 s (QGC's wait)"


@pytest.fixture
def qgc():
    conn, port = listen(*GCS)  # bound before vfc is told to send there
    cmd = [sys.executable, "-m", "vfc", "run", "--config", str(CONFIG), "--speed", "1"]
    cmd += ["--gcs", f"udpout:127.0.0.1:{port}", "--api", "none", "--duration", "300"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    q = Qgc(conn)
    try:
        q.until(
            "telemetry",
            lambda: all(k in q.last for k in ("HEARTBEAT", "GLOBAL_POSITION_INT", "EXTENDED_SYS_STATE")),
            10.0,
        )
        yield q
    finally:
        q.close()
        proc.kill()
        proc.communicate(timeout=10)


def _reposition(q: Qgc, heading: float = NAN, amsl: float = NAN) -> int:
    """PX4FirmwarePlugin's DO_REPOSITION as COMMAND_LONG: -1 (speed unchanged), CHANGE_MODE, 0, heading
    (radians), lat, lon (NaN: unchanged), AMSL altitude (NaN: unchanged)."""
    return q.command_long(DO_REPOSITION, -1.0, REPOSITION_CHANGE_MODE, 0.0, heading, NAN, NAN, amsl)


def test_takeoff_slider_heading_altitude_speed_goto_and_rtl(qgc):
    q = qgc
    home_amsl = q.amsl()
    # guidedModeTakeoff(3 m): NAV_TAKEOFF while disarmed; on ACCEPTED QGC arms (_mavCommandResult).
    assert q.command_long(NAV_TAKEOFF, -1, 0, 0, NAN, NAN, NAN, q.amsl() + 3.0) == ACCEPTED
    q.until("Takeoff mode shown, disarmed", lambda: q.mode() == TAKEOFF and not q.armed(), 2.0)
    assert q.rel_alt() < 0.05
    q.arm()
    q.until("in air", lambda: q.landed() == IN_AIR, 3.0)
    q.until("3 m reached, then Hold", lambda: abs(q.rel_alt() - 3.0) < 0.1 and q.mode() == HOLD, 10.0)

    # guidedModeChangeHeading: DO_REPOSITION with param4 the azimuth in radians (180 deg: south).
    assert _reposition(q, heading=math.radians(180.0)) == ACCEPTED
    q.until("heading 180 deg", lambda: abs(q.heading_deg() - 180.0) < 2.0, 6.0)

    # guidedModeChangeAltitude(+1.5 m, pause): pause (all NaN), then the new AMSL altitude.
    assert _reposition(q) == ACCEPTED
    new_amsl = home_amsl + q.rel_alt() + 1.5
    assert _reposition(q, amsl=new_amsl) == ACCEPTED
    q.until("altitude +1.5 m", lambda: abs(q.amsl() - new_amsl) < 0.1, 8.0)
    assert abs(q.heading_deg() - 180.0) < 2.0  # the heading asked before is kept

    # guidedModeChangeGroundSpeedMetersSecond(2): DO_CHANGE_SPEED(1, 2, -1, 0, NaN...).
    assert q.command_long(DO_CHANGE_SPEED, 1, 2.0, -1, 0, NAN, NAN, NAN) == ACCEPTED
    # guidedModeGotoLocation: COMMAND_INT DO_REPOSITION, frame GLOBAL, current AMSL altitude.
    gp = q.last["GLOBAL_POSITION_INT"]
    lat, lon = _offset(gp.lat * 1e-7, gp.lon * 1e-7, 8.0, 6.0)
    n0, e0, _ = q.ned()
    alt = q.amsl()
    p = (-1.0, REPOSITION_CHANGE_MODE, 0.0, NAN)
    assert q.command_int(DO_REPOSITION, FRAME_GLOBAL, p, lat, lon, alt) == ACCEPTED
    fastest = [0.0]

    def arrived() -> bool:
        g = q.last["GLOBAL_POSITION_INT"]
        fastest[0] = max(fastest[0], math.hypot(g.vx, g.vy) * 1e-2)
        n, e, _ = q.ned()
        return math.hypot(n - n0 - 8.0, e - e0 - 6.0) < 0.3 and abs(q.amsl() - alt) < 0.15

    q.until("go-to point reached", arrived, 15.0)
    assert 1.5 < fastest[0] < 2.2  # it flew at the speed asked (10 m: cruising most of the way)
    assert q.mode() == HOLD

    # guidedModeRTL: SET_MODE AUTO_RTL, judged from HEARTBEAT; it returns, lands and disarms itself.
    q.set_flight_mode(RTL)
    t_land = q.until(
        "landed at home",
        lambda: q.landed() == ON_GROUND and math.hypot(*q.ned()[:2]) < 0.3 and q.rel_alt() < 0.05,
        30.0,
    )
    t_off = q.until("disarmed after landing", lambda: not q.armed(), 5.0)
    assert t_off - t_land <= CFG.flight.disarm_land + 1.2  # COM_DISARM_LAND (+ one HEARTBEAT period)


def test_hold_on_the_ground_then_takeoff_by_mode_and_emergency_stop(qgc):
    q = qgc
    # Hold armed on the ground: it stays there until COM_DISARM_PRFLT disarms it (shortened here).
    q.mav.param_set_send(1, 1, b"COM_DISARM_PRFLT", 2.0, 9)
    q.expect("PARAM_VALUE", lambda m: m.param_id == "COM_DISARM_PRFLT" and m.param_value == 2.0)
    assert q.mode() == HOLD
    q.arm()
    t_arm = q.t_of["Armed"]
    t_off = q.until("auto-disarm on the ground", lambda: "Disarmed (no takeoff)" in q.t_of, 5.0)
    assert 1.8 <= t_off - t_arm <= 2.4 and q.rel_alt() < 0.05
    q.until("disarmed in HEARTBEAT", lambda: not q.armed(), 2.0)

    # startTakeoff: SET_MODE AUTO_TAKEOFF while disarmed, then arm: it climbs to MIS_TAKEOFF_ALT, holds.
    q.set_flight_mode(TAKEOFF)
    assert not q.armed() and q.rel_alt() < 0.05
    q.arm()
    alt = CFG.flight.takeoff_alt
    q.until("MIS_TAKEOFF_ALT reached, Hold", lambda: abs(q.rel_alt() - alt) < 0.1 and q.mode() == HOLD, 10.0)
    q.until("steady", lambda: abs(q.last["GLOBAL_POSITION_INT"].vz) < 5, 3.0)

    # Emergency stop (Vehicle::emergencyStop): ARM_DISARM(0, 21196): motors off at once, in the air.
    assert q.command_long(ARM_DISARM, 0.0, 21196.0) == ACCEPTED
    assert q.rel_alt() > 2.0  # the ACK came while it was still up there
    fastest = [0.0]

    def down() -> bool:
        fastest[0] = max(fastest[0], q.last["GLOBAL_POSITION_INT"].vz * 1e-2)
        return q.landed() == ON_GROUND and q.rel_alt() < 0.05

    q.until("fell to the ground", down, 3.0)
    assert fastest[0] > 3.0  # falling (a landing descends at MPC_LAND_SPEED, 0.7 m/s)
    q.until("disarmed in HEARTBEAT", lambda: not q.armed(), 1.5)


def _plan(home_lat: float, home_lon: float) -> list[tuple[int, int, tuple[float, ...], float, float, float]]:
    """A QGC plan for PX4 (no home item: sendHomePositionToVehicle() is false): takeoff at home to 3 m,
    two waypoints, relative altitudes. (command, frame, params 1-4, lat, lon, alt)."""
    a = _offset(home_lat, home_lon, 8.0, 0.0)
    b = _offset(home_lat, home_lon, 8.0, 8.0)
    return [
        (NAV_TAKEOFF, FRAME_GLOBAL_RELATIVE_ALT, (0.0, 0.0, 0.0, NAN), home_lat, home_lon, 3.0),
        (NAV_WAYPOINT, FRAME_GLOBAL_RELATIVE_ALT, (0.0, 0.0, 0.0, NAN), *a, 3.0),
        (NAV_WAYPOINT, FRAME_GLOBAL_RELATIVE_ALT, (0.0, 0.0, 0.0, NAN), *b, 4.0),
    ]


def _upload(q: Qgc, plan: list) -> int:
    """PlanManager::writeMissionItems: MISSION_COUNT, then MISSION_ITEM_INT for each MISSION_REQUEST_INT
    the vehicle sends; the vehicle ends with MISSION_ACK."""
    q.mav.mission_count_send(1, 1, len(plan), 0)
    while True:
        q.until("MISSION_REQUEST_INT or MISSION_ACK", lambda: q.box and any(
            m.get_type() in ("MISSION_REQUEST_INT", "MISSION_ACK") for m in q.box), 2.0)  # fmt: skip
        ack = q.take("MISSION_ACK")
        if ack is not None:
            assert ack.mission_type == 0
            return ack.type
        req = q.take("MISSION_REQUEST_INT")
        if req is None:
            continue
        cmd, frame, p, lat, lon, alt = plan[req.seq]
        q.mav.mission_item_int_send(
            1, 1, req.seq, frame, cmd, int(req.seq == 0), 1, *p, round(lat * 1e7), round(lon * 1e7), alt, 0
        )


def _download(q: Qgc) -> list[Any]:
    """PlanManager::loadFromVehicle: MISSION_REQUEST_LIST, MISSION_REQUEST_INT per item, MISSION_ACK."""
    q.mav.mission_request_list_send(1, 1, 0)
    n = q.expect("MISSION_COUNT").count
    items = []
    for seq in range(n):
        q.mav.mission_request_int_send(1, 1, seq, 0)
        items.append(q.expect("MISSION_ITEM_INT", lambda m, s=seq: m.seq == s))
    q.mav.mission_ack_send(1, 1, 0, 0)
    return items


def test_mission_upload_download_start_by_mode_and_land_by_mode(qgc):
    q = qgc
    gp = q.last["GLOBAL_POSITION_INT"]
    plan = _plan(gp.lat * 1e-7, gp.lon * 1e-7)
    assert _upload(q, plan) == ACCEPTED
    got = _download(q)
    assert [(m.command, m.frame, m.x, m.y, m.z) for m in got] == [
        (c, f, round(la * 1e7), round(lo * 1e7), pytest.approx(al)) for c, f, _, la, lo, al in plan
    ]
    # startMission: SET_MODE AUTO_MISSION while disarmed, HEARTBEAT shows it, then arm.
    q.set_flight_mode(MISSION)
    assert not q.armed() and q.rel_alt() < 0.05
    q.arm()
    wanted = [(0.0, 0.0, 3.0), (8.0, 0.0, 3.0), (8.0, 8.0, 4.0)]  # north, east, up
    for seq, (n, e, up) in enumerate(wanted):
        q.expect("MISSION_ITEM_REACHED", lambda m, s=seq: m.seq == s, sim_s=15.0)
        pn, pe, pd = q.ned()
        assert math.dist((pn, pe, -pd), (n, e, up)) < 0.4, (seq, (pn, pe, -pd))
    q.until("mission done: Hold", lambda: q.mode() == HOLD, 3.0)
    # guidedModeLand: SET_MODE AUTO_LAND; it lands where it is and disarms itself.
    q.set_flight_mode(LAND)
    q.until("landed", lambda: q.landed() == ON_GROUND and q.rel_alt() < 0.05, 15.0)
    n, e, _ = q.ned()
    assert math.hypot(n - 8.0, e - 8.0) < 0.3
    q.until("disarmed", lambda: not q.armed(), CFG.flight.disarm_land + 2.0)


def test_available_modes_as_qgc_requests_them(qgc):
    """StandardModes::requestMode: REQUEST_MESSAGE(AVAILABLE_MODES, index) from 1 until the last index."""
    q = qgc
    dev = pymav.development().MAVLink(None)
    modes = []
    index = 1
    while True:
        assert q.command_long(512, 435, index) == ACCEPTED
        raw = q.expect("UNKNOWN_435")  # not in pymavlink's `common`: decoded with its development dialect
        m = dev.decode(raw.get_msgbuf())
        assert (m.get_srcSystem(), m.get_srcComponent(), m.mode_index) == (1, 1, index)
        modes.append(m)
        if m.mode_index >= m.number_modes:
            break
        index += 1
    assert [(m.custom_mode, m.standard_mode, m.mode_name) for m in modes] == [
        (ALTCTL, 4, ""),
        (POSCTL, 1, ""),
        (MISSION, 7, ""),
        (HOLD, 0, "Hold"),
        (RTL, 5, ""),
        (OFFBOARD, 0, "Offboard"),
        (STABILIZED, 0, "Stabilized"),
        (TAKEOFF, 9, ""),
        (LAND, 8, ""),
        (ORBIT, 2, ""),
    ]
    not_selectable = {m.custom_mode for m in modes if m.properties & 2}
    # no mission uploaded, no offboard setpoints, no manual control input; Orbit: DO_ORBIT only
    assert not_selectable == {MISSION, OFFBOARD, ALTCTL, POSCTL, STABILIZED, ORBIT}
    assert {m.custom_mode for m in modes if not m.properties & 1} == {ALTCTL, POSCTL}  # not ADVANCED
    assert q.command_long(512, 435, len(modes) + 1) == DENIED  # QGC then keeps its own list
    q.set_flight_mode(LAND)  # a mode from the list, set by its custom_mode
    q.set_flight_mode(HOLD)
