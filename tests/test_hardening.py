"""Hostile input over a real UDP socket, in lockstep: each class of bad input is sent to a vehicle flying an
offboard setpoint, and afterwards it still flies that setpoint, in OFFBOARD, with a finite state; a bad
command, parameter or mission gets its refusal (COMMAND_ACK result, PARAM_VALUE with the old value,
MISSION_ACK error or a STATUSTEXT) and changes nothing."""

from __future__ import annotations

import math
import random
import socket
from pathlib import Path

import pytest

from vfc import config
from vfc.mavlink import pymav
from vfc.mavlink.testing import LiveSim

ROOT = Path(__file__).resolve().parents[1]
CONSISTENT = config.load(ROOT / "configs" / "consistent.toml")
OFFBOARD = 6 << 16
ACCEPTED, DENIED, UNSUPPORTED = 0, 2, 3
TARGET = (0.8, 0.5, -2.0)  # north, east, down, m
D = pymav.dialect()


@pytest.fixture
def flying():
    """A LiveSim in OFFBOARD on TARGET, with the setpoint stream as `sim.each`."""
    s = LiveSim(CONSISTENT)
    assert s.command(400, 1).result == ACCEPTED
    assert s.command(22).result == ACCEPTED
    s.each = lambda: s.setpoint_ned(*TARGET)
    s.run(1.0, s.each)
    s.mav.command_long_send(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0)
    assert s.wait("COMMAND_ACK", lambda m: m.command == 176, each=s.each).result == ACCEPTED
    s.run(5.0, s.each)
    _still_flying(s)
    s.clear()
    yield s
    s.close()


def _still_flying(s: LiveSim) -> None:
    s.run(2.0, s.each)
    assert all(math.isfinite(v) for v in s.vehicle.plant.x)
    assert s.vehicle.nonfinite_ticks == 0
    assert s.wait("HEARTBEAT", each=s.each).custom_mode == OFFBOARD
    s.take("LOCAL_POSITION_NED")
    m = s.wait("LOCAL_POSITION_NED", each=s.each)
    assert (m.x, m.y, m.z) == pytest.approx(TARGET, abs=0.05)


def _raw(s: LiveSim) -> tuple[socket.socket, tuple[str, int]]:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    return sock, ("127.0.0.1", s.ap.channels[0].link.local_port)


def _frame(msg, sysid: int = 77) -> bytes:
    mav = D.MAVLink(None, srcSystem=sysid, srcComponent=1)
    return bytes(msg.pack(mav))


def test_malformed_frames_bad_crc_unknown_ids_are_dropped(flying):
    s = flying
    sock, to = _raw(s)
    rng = random.Random(1)
    good = _frame(D.MAVLink_command_long_message(1, 1, 400, 0, 0, 21196, 0, 0, 0, 0, 0))  # force disarm
    bad_crc = good[:-1] + bytes([good[-1] ^ 0xFF])
    unknown = bytes([0xFD, 9, 0, 0, 3, 77, 1, 0xDE, 0xBC, 0x0A]) + bytes(9) + b"\x12\x34"
    bad_flags = bytes([good[0], good[1], 0x80]) + good[3:]
    v1_bad = bytes([0xFE, 33, 0, 77, 1, 76]) + bytes(33) + b"\0\0"
    junk = [
        bad_crc,
        unknown,
        bad_flags,
        v1_bad,
        good[: len(good) // 2],
        b"",
        b"\xfd",
        b"\xfd\xff" + bytes(300),
    ]

    def hostile():
        for _ in range(20):
            sock.sendto(rng.choice(junk), to)
            sock.sendto(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300))), to)
        s.each()

    s.run(2.0, hostile)
    assert s.vehicle.armed  # the force-disarm with a bad CRC or flags never ran
    assert s.take("COMMAND_ACK") == []
    assert sock.getsockname() not in s.ap.channels[0].link.peers  # junk never makes a reply peer
    sock.close()
    _still_flying(s)


def test_flood_from_many_peers_leaves_the_ground_station_its_telemetry(flying):
    s = flying
    socks = [_raw(s)[0] for _ in range(40)]
    to = _raw(s)[1]
    junk = _frame(D.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))[:-2] + b"\0\0"  # bad CRC

    def flood():
        for sk in socks:
            for _ in range(5):
                sk.sendto(junk, to)
        s.each()

    s.clear()
    s.run(3.0, flood)
    heartbeats = s.take("HEARTBEAT")
    assert len(heartbeats) >= 2, "the ground station lost its telemetry under the flood"
    for sk in socks:
        sk.close()
    _still_flying(s)


SETPOINTS = [
    (1, 0x0DF8, (math.nan, 0.0, -2.0)),
    (1, 0x0DF8, (math.inf, 0.0, -2.0)),
    (1, 0x0DF8, (1e30, 0.0, -2.0)),
    (1, 0x0DF8, (0.0, 500.0, -2.0)),  # outside the geofence
    (1, 0x0DC7, (math.nan, -math.inf, 1e30)),  # velocity fields
    (7, 0x0DF8, (math.nan, 0.0, 0.0)),  # offset frame
    (8, 0x0DF8, (-math.inf, 0.0, 0.0)),  # body frame
    (2, 0x0DF8, (0.0, 0.0, -2.0)),  # unsupported frame
    (1, 0x0DF9, (0.0, 0.0, -2.0)),  # partly masked position
    (1, 0x0FFF, (0.0, 0.0, -2.0)),  # nothing used
]


def test_bad_setpoints_are_ignored_whole(flying):
    s = flying

    def hostile():
        for frame, mask, (n, e, d) in SETPOINTS:
            s.mav.set_position_target_local_ned_send(
                0, 1, 1, frame, mask, n, e, d, n, e, d, n, e, d, math.nan, math.inf
            )
        s.mav.set_position_target_local_ned_send(0, 1, 1, 1, 0x09F8, 0, 0, -2, 0, 0, 0, 0, 0, 0, math.nan, 0)
        s.mav.set_position_target_global_int_send(0, 1, 1, 6, 0x0DF8, 2**31 - 1, -(2**31), math.nan,
                                                  0, 0, 0, 0, 0, 0, 0, 0)  # fmt: skip
        s.mav.set_position_target_global_int_send(0, 1, 1, 99, 0x0DF8, 0, 0, 2.0, 0, 0, 0, 0, 0, 0, 0, 0)
        s.each()

    s.run(2.0, hostile)
    texts = [m.text for m in s.take("STATUSTEXT")]
    assert any("Setpoint ignored" in t for t in texts), texts
    _still_flying(s)


I32 = 2**31 - 1
BAD_COMMANDS = [
    (400, (math.nan,)),
    (400, (1, math.inf)),
    (22, (0, 0, 0, 0, 0, 0, math.inf)),
    (22, (0, 0, 0, 0, 0, 0, 1e30)),
    (176, (math.nan, 6, 0)),
    (176, (0, 6, 0)),  # no custom-mode flag
    (176, (1, 99, 99)),
    (176, (1, 1e30, -1e30)),
    (192, (-1, 0, 0, math.inf, 0, 0, 0)),
    (192, (-1, 0, 0, 0, 1e30, 1e30, 1e30)),
    (178, (1, math.nan)),
    (178, (1, 1e9)),
    (300, (1e30,)),  # no mission
    (511, (math.nan, 1000)),
    (511, (1e30, 1)),
    (512, (1e30,)),
    (512, (-5,)),
    (31010, (math.nan, 0, 0, 1)),
    (31010, (1e9, 0, 0, 1)),
    (31010, (1, 0, 0, -1)),
    (31011, (0, 0, 1e3, 1)),
    (31012, (math.inf, 0, 0, 0, 1)),
    (420, (math.nan, 1, 1)),
    (420, (999, 1, 1)),
    (420, (101, 7, 1)),
    (420, (101, 1, 9)),
    (12345, ()),
    (0, ()),
    (65535, (math.nan,) * 7),
]


def test_bad_commands_are_refused_and_change_nothing(flying):
    s = flying
    for cmd, p in BAD_COMMANDS:
        full = (*p, *([0.0] * (7 - len(p))))
        s.mav.command_long_send(1, 1, cmd, 0, *full)
        ack = s.wait("COMMAND_ACK", lambda m, c=cmd: m.command == c, each=s.each)
        assert ack.result != ACCEPTED, (cmd, p)
    for x, y in ((I32, I32), (-(2**31), I32), (0, 0)):
        s.mav.command_int_send(1, 1, 6, 192, 0, 0, -1, 0, 0, math.inf, x, y, 1e30)
        assert s.wait("COMMAND_ACK", lambda m: m.command == 192, each=s.each).result != ACCEPTED
    _still_flying(s)


BAD_PARAMS = [
    ("MPC_XY_CRUISE", math.nan, 9),
    ("MPC_XY_CRUISE", math.inf, 9),
    ("MPC_XY_CRUISE", -1e30, 9),
    ("MPC_XY_CRUISE", 3.0, 99),  # unknown type
    ("CTL_CONTROLLER", 57.0, 6),  # not a choice index
    ("COM_OF_LOSS_T", math.nan, 6),
    ("SIM_DT", 0.002, 9),  # start-only
]


def test_bad_parameter_writes_answer_the_old_value(flying):
    s = flying
    before = s.vehicle.cfg
    for name, value, ptype in BAD_PARAMS:
        s.mav.param_set_send(1, 1, name.encode(), value, ptype)
        m = s.wait("PARAM_VALUE", lambda m, n=name: m.param_id == n, each=s.each)
        old = config.get_value(before, config.PARAMS_BY_NAME[name])
        if isinstance(old, float):
            assert m.param_value == pytest.approx(old, rel=1e-6), name
    for raw in (b"NO_SUCH_PARAM", b"\xff\xfe\x00bad", b""):
        s.mav.param_set_send(1, 1, raw, 1.0, 9)
        s.mav.param_request_read_send(1, 1, raw, -1)
    s.mav.param_request_read_send(1, 1, b"", 2**15 - 1)
    s.run(0.5, s.each)
    assert s.vehicle.cfg == before
    assert any("no such parameter" in m.text for m in s.take("STATUSTEXT"))
    _still_flying(s)


def _item(seq: int, frame: int, cmd: int, x: float, y: float, z: float, p=(0.0, 0.0, 0.0, math.nan)):
    return D.MAVLink_mission_item_message(1, 1, seq, frame, cmd, 0, 1, *p, x, y, z, 0)


BAD_MISSIONS = [
    [_item(0, 1, 16, math.nan, 0.0, -2.0)],
    [_item(0, 1, 16, 1e30, 0.0, -2.0)],
    [_item(0, 3, 16, 1e30, -1e30, 10.0)],
    [_item(0, 1, 16, 0.0, 0.0, -2.0, (math.nan, math.inf, 0, 1e30)), _item(1, 99, 16, 0, 0, 0)],
    [_item(0, 1, 99, 0.0, 0.0, -2.0)],  # a NAV command vfc does not fly
]


def test_bad_mission_uploads_are_refused(flying):
    s = flying
    for items in BAD_MISSIONS:
        s.mav.mission_count_send(1, 1, len(items), 0)
        for it in items:
            s.wait("MISSION_REQUEST_INT", lambda m, q=it.seq: m.seq == q, each=s.each)
            s.mav.send(it)
        assert s.wait("MISSION_ACK", each=s.each).type != ACCEPTED, items
    s.mav.mission_count_send(1, 1, 3, 99)  # unknown mission type
    assert s.wait("MISSION_ACK", each=s.each).type == UNSUPPORTED
    s.mav.send(_item(0, 1, 16, 0, 0, -2))  # an item without an upload
    assert s.wait("MISSION_ACK", each=s.each).type != ACCEPTED
    s.mav.mission_request_int_send(1, 1, 65535, 0)
    s.mav.mission_set_current_send(1, 1, 65535)
    s.run(0.5, s.each)
    assert s.vehicle.mission == ()
    _still_flying(s)


def test_odd_but_valid_messages_do_not_disturb(flying):
    """TIMESYNC, PING, FTP, SET_MODE and heartbeats with extreme fields, and messages for other systems."""
    s = flying
    for _ in range(3):
        s.mav.timesync_send(0, -(2**63))
        s.mav.ping_send(2**64 - 1, 2**32 - 1, 0, 0)
        s.mav.file_transfer_protocol_send(0, 1, 1, [255] * 251)
        s.mav.set_mode_send(1, 1, 0xFFFFFFFF)
        s.mav.set_mode_send(1, 0, 0)
        s.mav.heartbeat_send(255, 255, 255, 2**32 - 1, 255, 255)
        s.mav.command_long_send(2, 1, 400, 0, 0, 21196, 0, 0, 0, 0, 0)  # force disarm, other system
        s.mav.command_long_send(1, 7, 400, 0, 0, 21196, 0, 0, 0, 0, 0)  # ... other component
        s.run(0.1, s.each)
    assert s.vehicle.armed
    _still_flying(s)
