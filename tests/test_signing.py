"""MAVLink 2 signing over a real socket (lockstep LiveSim, pymavlink's own signing on the client side):
unsigned or wrongly signed commands, setpoints, parameter writes and mission uploads are refused with a
rate-limited STATUSTEXT, signed ones accepted, telemetry signed, replays and forgeries refused, the
timestamp never goes back across restarts, SETUP_SIGNING only with the current key."""

from __future__ import annotations

import socket
from pathlib import Path

import pytest

from vfc import config
from vfc.errors import VfcError
from vfc.mavlink import pymav
from vfc.mavlink.signing import DEFAULT_UNSIGNED, REFUSED_TEXT, Signing, now_stamp, policy_ids, read_key
from vfc.mavlink.testing import LiveSim, TimedOut

ROOT = Path(__file__).resolve().parents[1]
CONSISTENT = config.load(ROOT / "configs" / "consistent.toml")
KEY = bytes(range(32))
OTHER = bytes(range(1, 33))
D = pymav.dialect()
SAFETY_ARMED = 128


@pytest.fixture
def signed(tmp_path):
    signing = Signing(KEY, policy_ids(D, DEFAULT_UNSIGNED), tmp_path / "ts", tmp_path / "key")
    s = LiveSim(CONSISTENT, taps=(signing,))
    s.signing = signing
    yield s
    s.signing.close()
    s.close()


def _sign(s: LiveSim, key: bytes | None) -> None:
    if key is None:
        s.client.disable_signing()
    else:
        s.client.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=lambda *_: True)


def _no_ack(s: LiveSim, cmd: int) -> None:
    with pytest.raises(TimedOut):
        s.wait("COMMAND_ACK", lambda m: m.command == cmd, timeout_s=0.5)


def test_unsigned_arm_refused_signed_arm_accepted(signed):
    s = signed
    s.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    _no_ack(s, 400)
    assert not s.vehicle.armed
    assert any(m.text == REFUSED_TEXT for m in s.take("STATUSTEXT"))
    _sign(s, KEY)
    assert s.command(400, 1).result == 0
    assert s.vehicle.armed
    assert s.wait("HEARTBEAT").get_signed()  # telemetry is signed (checked by the client's key)


def test_wrong_key_refused_and_refusals_rate_limited(signed):
    s = signed
    _sign(s, OTHER)
    for _ in range(20):
        s.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
        s.run(0.1)
    assert not s.vehicle.armed
    assert s.signing.refused >= 20
    texts = [m for m in s.take("STATUSTEXT") if m.text == REFUSED_TEXT]
    assert 1 <= len(texts) <= 1 + 2 / 5.0  # at most one per 5 s


def test_unsigned_setpoints_params_and_missions_refused_heartbeats_kept(signed):
    s = signed
    before = s.vehicle.cfg
    for _ in range(10):
        s.setpoint_ned(0, 0, -3)
        s.mav.param_set_send(1, 1, b"MPC_XY_CRUISE", 3.0, 9)
        s.mav.mission_count_send(1, 1, 1, 0)
        s.mav.heartbeat_send(6, 8, 0, 0, 4, 3)
        s.run(0.05)
    assert s.vehicle.cfg == before
    assert s.vehicle._ob is None  # no setpoint taken
    assert s.take("PARAM_VALUE") == [] and s.take("MISSION_REQUEST_INT") == []
    assert s.vehicle._gcs_t is not None  # the unsigned GCS HEARTBEAT was accepted (policy)
    _sign(s, KEY)
    s.mav.param_set_send(1, 1, b"MPC_XY_CRUISE", 3.0, 9)
    assert s.wait("PARAM_VALUE", lambda m: m.param_id == "MPC_XY_CRUISE").param_value == pytest.approx(3.0)


def test_replayed_and_forged_frames_refused_without_locking_out_the_key_holder(signed):
    s = signed
    _sign(s, KEY)
    arm = _arm_frame(s)
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    to = ("127.0.0.1", s.ap.channels[0].link.local_port)
    raw.sendto(arm, to)
    s.run(0.1)
    assert s.vehicle.armed
    assert s.command(400, 0).result == 0 and not s.vehicle.armed
    raw.sendto(arm, to)  # the same signed frame again: its timestamp is old
    s.run(0.2)
    assert not s.vehicle.armed
    # A forgery on the key holder's stream with a timestamp far ahead must not make its frames "old".
    forged = bytearray(_arm_frame(s))
    forged[-12:-6] = (2**48 - 1).to_bytes(6, "little")
    raw.sendto(bytes(forged), to)
    s.run(0.1)
    raw.close()
    assert not s.vehicle.armed
    assert s.command(400, 1).result == 0


def _arm_frame(s: LiveSim) -> bytes:
    return bytes(D.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(s.client.mav))


def test_timestamp_persisted_and_monotonic_across_restarts(tmp_path):
    state = tmp_path / "ts"
    first = Signing(KEY, frozenset(), state)
    with LiveSim(CONSISTENT, taps=(first,)) as s:
        s.run(2.0)  # signed telemetry: the channel's timestamp moves on
        used = first.current()
        first.close()
    assert int(state.read_text()) == used
    second = Signing(KEY, frozenset(), state)
    assert second.timestamp > used and second.timestamp >= now_stamp() - 100


def test_setup_signing_needs_the_current_key(signed, tmp_path):
    s = signed
    s.mav.setup_signing_send(1, 1, list(OTHER), now_stamp())
    s.run(0.2)
    assert s.signing.key == KEY
    _sign(s, KEY)
    s.mav.setup_signing_send(1, 1, list(OTHER), now_stamp())
    s.wait("STATUSTEXT", lambda m: "key changed" in m.text)
    assert s.signing.key == OTHER and read_key(tmp_path / "key") == OTHER
    _sign(s, OTHER)
    assert s.command(400, 1).result == 0


def test_policy_and_key_file_errors(tmp_path):
    with pytest.raises(VfcError, match="never accepted unsigned"):
        policy_ids(D, ["SETUP_SIGNING"])
    with pytest.raises(VfcError, match="no MAVLink message"):
        policy_ids(D, ["NOT_A_MESSAGE"])
    bad = tmp_path / "k"
    bad.write_bytes(b"short")
    with pytest.raises(VfcError, match="32 raw bytes or 64 hex"):
        read_key(bad)
    bad.write_text(KEY.hex() + "\n")
    assert read_key(bad) == KEY


def test_vfc_run_with_a_bad_key_file_is_a_one_line_error(run_vfc, tmp_path):
    key = tmp_path / "key"
    key.write_bytes(b"x" * 5)
    r = run_vfc(["run", "--config", str(ROOT / "configs" / "consistent.toml"), "--gcs", "none", "--api",
                 "none", "--signing-key", str(key), "--duration", "0"], timeout=60)  # fmt: skip
    assert r.returncode == 2
    assert r.stderr.strip().splitlines()[-1].startswith("vfc: --signing-key")
