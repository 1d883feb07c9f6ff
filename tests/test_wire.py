"""The lean MAVLink 2 encoder writes pymavlink's bytes; frames of one tick leave in one datagram."""

from __future__ import annotations

import socket

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vfc import config
from vfc.mavlink import pymav
from vfc.mavlink.autopilot import Autopilot
from vfc.mavlink.links import DATAGRAM_MAX
from vfc.mavlink.streams import DEFAULT_HZ
from vfc.mavlink.wire import Encoder, encoder
from vfc.scenario import Scenario
from vfc.vehicle import Vehicle

D = pymav.dialect()


class _Sink:
    def __init__(self) -> None:
        self.frames: list[bytes] = []

    def write(self, buf: bytes) -> None:
        self.frames.append(bytes(buf))


def _reference(msg, seq: int, sysid: int = 1, compid: int = 1) -> bytes:
    """pymavlink's own frame of msg at this sequence number."""
    mav = D.MAVLink(_Sink(), srcSystem=sysid, srcComponent=compid)
    mav.seq = seq
    return bytes(msg.pack(mav))


def _flying_autopilot() -> Autopilot:
    cfg = config.load("configs/consistent.toml")
    v = Vehicle(cfg, Scenario.from_config(cfg).initial)
    v.fly_scenario()
    v.run_ticks(1200)  # in flight: every field away from its default
    return Autopilot(v, [])


def test_every_stream_frame_is_the_bytes_pymavlink_writes() -> None:
    ap = _flying_autopilot()
    built = 0
    for msgid in ap.telemetry.builders:
        msg = ap.telemetry.build(msgid)
        if msg is None:  # nothing to send now: ORBIT_EXECUTION_STATUS outside Orbit (test_orbit.py)
            continue
        enc = encoder(type(msg))
        if enc is None:
            continue
        for seq in (0, 1, 200, 255):
            assert enc.frame(msg, seq, 7, 1) == _reference(msg, seq, 7, 1), msg.get_type()
        built += 1
    assert built >= len(DEFAULT_HZ) - 1  # all default streams take the lean path (none has char fields)


def test_messages_with_text_fields_keep_pymavlink() -> None:
    assert Encoder.make(D.MAVLink_statustext_message) is None
    assert Encoder.make(D.MAVLink_param_value_message) is None
    assert encoder(D.MAVLink_command_ack_message) is not None


def test_a_payload_of_zeros_keeps_one_byte_as_pymavlink_does() -> None:
    msg = D.MAVLink_attitude_message(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    frame = encoder(type(msg)).frame(msg, 3, 1, 1)
    assert frame == _reference(msg, 3) and frame[1] == 1  # payload length byte


def test_a_wrong_array_length_is_an_error_not_a_short_frame() -> None:
    msg = D.MAVLink_actuator_output_status_message(0, 1, [0.0] * 31 + [1.0])
    msg.actuator = [1.0] * 5
    with pytest.raises(ValueError, match="actuator"):
        encoder(type(msg)).frame(msg, 0, 1, 1)


floats = st.floats(width=32, allow_nan=True, allow_infinity=True)


@settings(max_examples=300, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.lists(floats, min_size=6, max_size=6),
    st.integers(0, 255),
    st.integers(1, 255),
)
def test_attitude_frames_match_for_any_values(ms: int, v: list[float], seq: int, sysid: int) -> None:
    msg = D.MAVLink_attitude_message(ms, *v)
    assert encoder(type(msg)).frame(msg, seq, sysid, 1) == _reference(msg, seq, sysid, 1)


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**64 - 1), st.lists(floats, min_size=32, max_size=32), st.integers(0, 255))
def test_array_frames_match_for_any_values(us: int, vals: list[float], seq: int) -> None:
    msg = D.MAVLink_actuator_output_status_message(us, 0xFFF, vals)
    assert encoder(type(msg)).frame(msg, seq, 1, 1) == _reference(msg, seq)


i32 = st.integers(-(2**31), 2**31 - 1)


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**32 - 1), i32, i32, i32, st.integers(-(2**15), 2**15 - 1), st.integers(0, 35999))
def test_integer_frames_match_for_any_values(ms: int, lat: int, lon: int, alt: int, v: int, hdg: int) -> None:
    msg = D.MAVLink_global_position_int_message(ms, lat, lon, alt, alt // 2, v, -v // 2, 0, hdg)
    assert encoder(type(msg)).frame(msg, 9, 1, 1) == _reference(msg, 9)


def test_one_tick_of_streams_is_one_datagram_that_pymavlink_parses_whole() -> None:
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(2.0)
    port = rx.getsockname()[1]
    cfg = config.load("configs/consistent.toml")
    ap = Autopilot(Vehicle(cfg), [f"udpout:127.0.0.1:{port}"])
    try:
        ap.start()  # every stream is due at tick 0
        data = rx.recv(65535)
        assert len(data) <= DATAGRAM_MAX
        parser = D.MAVLink(None)
        msgs = parser.parse_buffer(data)
        types = [m.get_type() for m in msgs]
        assert types[0] == "HEARTBEAT" and len(types) >= 5, types
        assert [m.get_seq() for m in msgs] == list(range(len(msgs)))  # nothing lost inside
        assert all(m.get_srcSystem() == 1 for m in msgs)
        seen = list(types)
        while True:  # the rest of tick 0 follows in further datagrams, each under the limit
            try:
                rx.settimeout(0.2)
                more = rx.recv(65535)
            except TimeoutError:
                break
            assert len(more) <= DATAGRAM_MAX
            seen += [m.get_type() for m in parser.parse_buffer(more)]
        want = {D.mavlink_map[i].msgname for i in DEFAULT_HZ} - {"ORBIT_EXECUTION_STATUS"}  # only orbiting
        assert want <= set(seen), want - set(seen)
    finally:
        ap.close()
        rx.close()


def test_replies_leave_in_the_same_poll_not_a_tick_later() -> None:
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    gcs.settimeout(2.0)
    ap = Autopilot(
        Vehicle(config.load("configs/consistent.toml")), [f"udpout:127.0.0.1:{gcs.getsockname()[1]}"]
    )
    try:
        ap.start()
        parser = D.MAVLink(None)
        gcs.settimeout(0.2)
        try:
            while True:
                parser.parse_buffer(gcs.recv(65535))  # tick 0's streams
        except TimeoutError:
            pass
        me = D.MAVLink(_Sink(), srcSystem=255, srcComponent=190)
        cmd = D.MAVLink_command_long_message(1, 1, D.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
        gcs.sendto(cmd.pack(me), ("127.0.0.1", ap.channels[0].link.local_port))
        for _ in range(200):  # poll only: no emit() in between, so nothing else flushes the link
            ap.poll(ap.vehicle.k)
            gcs.setblocking(False)
            try:
                data = gcs.recv(65535)
                break
            except BlockingIOError:
                continue
        else:
            raise AssertionError("no reply after 200 polls")
        types = [m.get_type() for m in parser.parse_buffer(data)]
        assert "COMMAND_ACK" in types and "AUTOPILOT_VERSION" in types, types
    finally:
        ap.close()
        gcs.close()
