"""The Zenoh bus on its own: payload schemas and validation, and real Zenoh sessions on 127.0.0.1
(each test its own port and namespace) for commands, parameter queries answered from a loop thread,
info, liveliness and callback error accounting. Waits are on conditions with deadlines, never sleeps.
"""

from __future__ import annotations

import json
import math
import struct
import threading

import pytest

from ground.bus import BusError, GroundBus, wait_for
from vfc import config
from vfc.bus import schema
from vfc.bus.testing import loopback_pair
from vfc.bus.zenoh_backend import (
    ActionCmd,
    BusConfig,
    DisturbCmd,
    ParamRequest,
    SetpointCmd,
    ZenohBus,
)
from vfc.errors import ConfigError

# ---- schema -----------------------------------------------------------------------------------------


def test_state_record_round_trip_and_layout():
    x = [0.5, -1.25, 2.0, 0.1, 0.2, -0.3, 0.01, -0.02, 1.5, 0.3, -0.4, 0.5, 800.0, 810.0, 820.0, 830.0]
    tau = [0.01, 0.02, 0.03, 0.04]
    data = schema.encode_state(7, 42, 12.345, x, tau, schema.MODE_CODES["offboard"], schema.FLAG_ARMED)
    assert len(data) == schema.STATE_SIZE == 96
    rec = schema.decode_state(data)
    assert (rec.sysid, rec.seq, rec.t_s, rec.mode_name, rec.armed) == (7, 42, 12.345, "offboard", True)
    assert rec.pos_enu_m == pytest.approx(x[0:3], rel=1e-6)
    assert rec.rotor_rads == pytest.approx(x[12:16], rel=1e-6)
    assert rec.tau_nm == pytest.approx(tau, rel=1e-6)
    # The documented offsets: version byte first, t_s as a little-endian double at byte 8.
    assert data[0] == schema.SCHEMA_VERSION
    assert struct.unpack_from("<d", data, 8)[0] == 12.345
    assert struct.unpack_from("<4f", data, 80) == pytest.approx(tau, rel=1e-6)


def test_state_record_rejects_other_versions_and_sizes():
    data = bytearray(schema.encode_state(1, 0, 0.0, [0.0] * 16, [0.0] * 4, 1, 0))
    data[0] = 2
    with pytest.raises(ValueError, match="version 2"):
        schema.decode_state(bytes(data))
    with pytest.raises(ValueError, match="bytes"):
        schema.decode_state(bytes(data[:-1]))


def test_mode_codes_cover_the_vehicle_modes():
    import enum

    names = ("hold", "takeoff", "mission", "rtl", "land", "offboard")  # vfc.vehicle.Mode
    Mode = enum.Enum("Mode", {n.upper(): n for n in names})
    for m in Mode:
        assert schema.mode_code(m) != schema.MODE_UNKNOWN, m
    assert schema.mode_code("AUTO_LOITER") == schema.MODE_CODES["hold"]
    assert schema.mode_code(object()) == schema.MODE_UNKNOWN


def test_setpoint_decoding_keeps_unset_fields_unset_and_wraps_yaw():
    sp = schema.decode_setpoint(b'{"pos_enu_m": [1, 2, 3], "yaw_rad": 4.0}')
    assert sp.pos_enu_m == (1.0, 2.0, 3.0) and sp.vel_enu_mps is None and sp.acc_enu_mps2 is None
    assert sp.yaw_rad == pytest.approx(4.0 - 2 * math.pi)
    back = schema.decode_setpoint(schema.encode_setpoint(sp))
    assert back == sp


@pytest.mark.parametrize(
    ("payload", "reason"),
    [
        (b'{"pos_enu_m": [1, NaN, 3]}', "pos_enu_m\\[1\\]"),
        (b'{"pos_enu_m": [1, 2, Infinity]}', "finite"),
        (b'{"pos_enu_m": [1, 2, 3e9]}', "allowed"),
        (b'{"pos_enu_m": [1, 2]}', "3 numbers"),
        (b'{"pos_enu_m": [1, 2, 3], "speed": 4}', "unknown field"),
        (b'{"yaw_rad": 1}', "at least one"),
        (b'{"vel_enu_mps": [1, 2, "3"]}', "number"),
        (b'{"vel_enu_mps": [0, 0, 0], "yaw_rate_rads": 1e3}', "yaw_rate_rads"),
        (b"[1, 2, 3]", "JSON object"),
        (b"\xff\xfe", "JSON"),
    ],
)
def test_bad_setpoints_are_rejected_whole_with_a_reason(payload, reason):
    with pytest.raises(schema.BadCommand, match=reason):
        schema.decode_setpoint(payload)


def test_disturbances_use_the_scenario_names_units_and_ranges():
    c = schema.decode_disturb("force", b'{"pulse_fx": 1.5, "pulse_fz": -2, "pulse_duration": 0.1}')
    assert c.disturbance.force_enu_n == (1.5, 0.0, -2.0) and c.duration_s == 0.1
    c = schema.decode_disturb("rotor", b'{"pulse_rotor": 0.01, "pulse_duration": 0}')
    assert c.disturbance.rotor_torque_nm == (0.01,) * 4 and c.duration_s == 0.0
    c = schema.decode_disturb("wind", b'{"wind_y": 3}')
    assert c.disturbance.wind_enu_mps == (0.0, 3.0, 0.0) and c.duration_s is None
    spec = config.PARAMS_BY_NAME["SCN_PULSE_FX"]
    with pytest.raises(schema.BadCommand, match="SCN_PULSE_FX"):
        schema.decode_disturb("force", json.dumps({"pulse_fx": spec.max * 2, "pulse_duration": 1}))
    with pytest.raises(schema.BadCommand, match="pulse_duration"):
        schema.decode_disturb("force", b'{"pulse_fx": 1}')
    with pytest.raises(schema.BadCommand, match="more than 0"):
        schema.decode_disturb("torque", b'{"pulse_tx": 0.1, "pulse_duration": 0}')
    with pytest.raises(schema.BadCommand, match="unknown field"):
        schema.decode_disturb("force", b'{"pulse_tx": 1, "pulse_duration": 1}')
    with pytest.raises(schema.BadCommand, match="kind"):
        schema.decode_disturb("gust", b"{}")
    with pytest.raises(schema.BadCommand, match="SCN_WIND_X"):
        schema.decode_disturb("wind", b'{"wind_x": NaN}')


def test_param_values_are_validated_against_the_table():
    spec = config.PARAMS_BY_NAME["ATT_ALPHA_R"]
    assert schema.decode_param_value(spec, b"3.5") == 3.5
    assert schema.decode_param_value(spec, b'{"value": 2}') == 2.0
    for bad in (b"NaN", b"-1", b"true", b'"x"', b"{}"):
        with pytest.raises(schema.BadCommand, match="ATT_ALPHA_R"):
            schema.decode_param_value(spec, bad)


def test_bus_config_defaults_open_no_listener_and_no_multicast():
    cfg = BusConfig().zenoh_config()
    assert json.loads(cfg.get_json("listen/endpoints")) == []
    assert json.loads(cfg.get_json("connect/endpoints")) == []
    assert json.loads(cfg.get_json("scouting/multicast/enabled")) is False
    assert json.loads(cfg.get_json("mode")) == "peer"
    with pytest.raises(ConfigError, match="zenoh-connect"):
        BusConfig(mode="client").check()
    with pytest.raises(ConfigError, match="allowed"):
        BusConfig(mode="server").check()
    with pytest.raises(ConfigError, match="base tick"):
        ZenohBus(BusConfig(state_rate_hz=2000.0), 1, 0.001)


# ---- real sessions ----------------------------------------------------------------------------------


@pytest.fixture
def pair():
    """A vehicle-side bus listening on its own port and a ground peer connected to it, own namespace."""
    vcfg, gcfg = loopback_pair()
    bus = ZenohBus(vcfg, sysid=3, dt_s=0.001, info={"name": "test"})
    bus.start()
    ground = GroundBus(gcfg)
    try:
        with ground:
            wait_for(lambda: 3 in ground.alive(0.5), 5.0, "the vehicle's liveliness token")
            yield bus, ground
    finally:
        bus.close()
    assert not bus.is_open


def test_commands_arrive_in_the_inbox_validated(pair):
    bus, ground = pair
    ground.setpoint(3, schema.SetpointCommand(pos_enu_m=(1.0, 2.0, 3.0), yaw_rad=0.5))
    ground.disturb(3, "force", {"pulse_fx": 1.0, "pulse_duration": 0.2})
    ground.action(3, "arm")
    got: list = []
    wait_for(lambda: got.extend(bus.poll()) or len(got) >= 3, 5.0, "three commands")
    by_type = {type(c): c for c in got}  # three keys, three subscribers: no order between them
    assert by_type[SetpointCmd].setpoint.pos_enu_m == (1.0, 2.0, 3.0)
    assert by_type[DisturbCmd].command.disturbance.force_enu_n == (1.0, 0.0, 0.0)
    assert by_type[ActionCmd].action == "arm"
    assert bus.stats.callback_errors == 0


def test_a_bad_command_is_rejected_whole_with_an_event(pair):
    bus, ground = pair
    events: list = []
    ground.subscribe_json(3, "event", lambda _k, e: events.append(e))
    ground._session.put(ground.key(3, "cmd/setpoint"), b'{"pos_enu_m": [1, NaN, 3]}')
    wait_for(lambda: events, 5.0, "the rejection event")
    assert events[0]["kind"] == "rejected" and "pos_enu_m[1]" in events[0]["text"]
    assert bus.stats.rejected == 1 and bus.poll() == []
    with pytest.raises(BusError, match="unknown field"):
        ground.disturb(3, "force", {"fx": 1.0})


def test_exceptions_in_callbacks_are_caught_and_counted(pair, monkeypatch):
    bus, ground = pair

    def boom(_payload):
        raise RuntimeError("injected fault")

    monkeypatch.setattr(schema, "decode_action", boom)
    ground.action(3, "arm")
    wait_for(lambda: bus.stats.callback_errors == 1, 5.0, "the counted callback error")
    assert "injected fault" in bus.stats.errors[0]
    monkeypatch.undo()
    ground.action(3, "disarm")  # the subscriber still works after the fault
    got: list = []
    wait_for(lambda: got.extend(bus.poll()) or got, 5.0, "the next command")
    assert got[0] == ActionCmd("disarm")


def serve_params(bus: ZenohBus, stop: threading.Event, holder: dict) -> threading.Thread:
    """A stand-in for the vehicle loop: answers parameter requests from its own thread."""

    def run():
        while not stop.is_set():
            for req in bus.poll():
                assert isinstance(req, ParamRequest)
                holder["threads"].add(threading.get_ident())
                if req.value is not None:
                    try:
                        holder["cfg"] = config.with_value(holder["cfg"], req.names[0], req.value)
                    except ConfigError as exc:
                        bus.answer_param(req, error=str(exc))
                        continue
                specs = [config.PARAMS_BY_NAME[n] for n in req.names]
                bus.answer_param(req, [(s, config.get_value(holder["cfg"], s)) for s in specs])
            stop.wait(0.001)

    th = threading.Thread(target=run, daemon=True)
    th.start()
    return th


def test_params_are_answered_by_the_loop_thread_on_their_own_keys(pair):
    bus, ground = pair
    holder = {"cfg": config.Config(), "threads": set()}
    stop = threading.Event()
    th = serve_params(bus, stop, holder)
    try:
        assert ground.param_get(3, "ATT_ALPHA_R") == 8.0
        assert ground.param_set(3, "ATT_ALPHA_R", 6.5) == 6.5
        assert holder["cfg"].attitude.alpha_roll == 6.5
        assert ground.param_get(3, "ATT_ALPHA_R") == 6.5
        with pytest.raises(BusError, match="allowed"):
            ground.param_set(3, "ATT_ALPHA_R", -1.0)
        with pytest.raises(BusError, match="tau_b"):  # a cross-check that needs the loop's config
            ground.param_set(3, "SCN_TAU_B", 0.5)
        with pytest.raises(BusError, match="no such parameter"):
            ground.param_get(3, "NOPE_NOPE")
        everything = ground.params(3)
        assert len(everything) == len(config.PARAMS) and everything["ATT_ALPHA_R"] == 6.5
        assert holder["threads"] == {th.ident}
    finally:
        stop.set()
        th.join(5.0)
    assert bus.stats.callback_errors == 0


def test_info_and_liveliness(pair):
    bus, ground = pair
    info = ground.info(3)
    assert info["sysid"] == 3 and info["name"] == "test" and info["schema_version"] == 1
    assert info["state_rate_hz"] == 100.0
    seen: list = []
    ground.watch_alive(lambda sysid, alive: seen.append((sysid, alive)))
    wait_for(lambda: (3, True) in seen, 5.0, "the token in the liveliness history")
    bus.close()
    wait_for(lambda: (3, False) in seen, 2.0, "the token's removal")
    assert ground.alive(0.5) == []
