"""What the live vehicle says, read by real pymavlink tools: long STATUSTEXT in MAVLink 2 chunks (as PX4
sends and QGC joins them), HEARTBEAT base_mode flags by mode (as PX4 sets them; mavsummarize counts
autonomous sections from them), and a --tlog with two links holding every frame once (read by mavutil)."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

from vfc import config
from vfc.mavlink import pymav
from vfc.mavlink.autopilot import Autopilot
from vfc.mavlink.testing import LiveSim
from vfc.mavlink.tlog import Tlog
from vfc.runtime.clock import LockstepClock
from vfc.runtime.live import live_loop
from vfc.vehicle import Vehicle

ROOT = Path(__file__).resolve().parents[1]
CONSISTENT = config.load(ROOT / "configs" / "consistent.toml")
HOLD, TAKEOFF, LAND, OFFBOARD = 4 << 16 | 3 << 24, 4 << 16 | 2 << 24, 4 << 16 | 6 << 24, 6 << 16
CUSTOM, AUTO, GUIDED, STABILIZE, ARMED = 1, 4, 8, 16, 128
ACCEPTED = 0


def _chunks(s: LiveSim) -> list[list]:
    """The STATUSTEXTs received, grouped: a single one (id 0) alone, chunks by their shared id."""
    groups: dict[int, list] = {}
    out: list[list] = []
    for m in s.take("STATUSTEXT"):
        if m.id == 0:
            out.append([m])
        elif m.id not in groups:
            groups[m.id] = [m]
            out.append(groups[m.id])
        else:
            groups[m.id].append(m)
    return out


def test_a_long_refusal_arrives_whole_in_chunks(sim):
    sim.mav.param_set_send(1, 1, b"MIS_TAKEOFF_ALT", 1000.0, 9)
    sim.wait("PARAM_VALUE", lambda m: m.param_id == "MIS_TAKEOFF_ALT")
    sim.run(0.1)
    (chunks,) = [g for g in _chunks(sim) if g[0].text.startswith("MIS_TAKEOFF_ALT")]
    want = "MIS_TAKEOFF_ALT refused: got 1000.0; allowed: a number in [0.2, 100] m"
    assert len(want) > 50 and len(chunks) == 2
    assert chunks[0].id != 0 and {c.id for c in chunks} == {chunks[0].id}
    assert [c.chunk_seq for c in chunks] == [0, 1]
    assert len(chunks[0].text) == 50 and len(chunks[-1].text) < 50  # the short last chunk ends it
    assert "".join(c.text for c in chunks) == want
    assert all(c.get_msgbuf()[0] == 0xFD and c.severity == 4 for c in chunks)  # MAVLink 2, WARNING


def test_chunk_ids_differ_and_a_text_of_whole_chunks_still_ends_with_a_short_one(sim):
    sim.clear()
    sim.ap.statustext(6, "a" * 100)
    sim.ap.statustext(6, "b" * 120)
    sim.ap.statustext(6, "c" * 50)  # fits one STATUSTEXT: id 0
    sim.run(0.1)
    a, b, c = _chunks(sim)
    assert [len(m.text) for m in a] == [50, 50, 1] and "".join(m.text for m in a).rstrip() == "a" * 100
    assert [len(m.text) for m in b] == [50, 50, 20] and "".join(m.text for m in b) == "b" * 120
    assert a[0].id != b[0].id and 0 not in (a[0].id, b[0].id)
    assert len(c) == 1 and c[0].id == 0 and c[0].text == "c" * 50


def test_heartbeat_base_mode_has_px4s_flags_in_every_mode(sim):
    """PX4 (mavlink_messages.cpp get_mavlink_navigation_mode): AUTO_* and OFFBOARD set custom, auto,
    guided and stabilize; armed adds safety-armed."""
    flags = CUSTOM | AUTO | GUIDED | STABILIZE
    assert sim.wait("HEARTBEAT", lambda m: m.custom_mode == HOLD).base_mode == flags  # disarmed
    assert sim.command(400, 1).result == ACCEPTED
    assert sim.command(22, math.nan, 0, 0, math.nan, math.nan, math.nan, math.nan).result == ACCEPTED
    assert sim.wait("HEARTBEAT", lambda m: m.custom_mode == TAKEOFF).base_mode == flags | ARMED
    assert sim.wait("HEARTBEAT", lambda m: m.custom_mode == HOLD, timeout_s=10).base_mode == flags | ARMED

    def each():
        sim.setpoint_ned(0.0, 0.0, -2.5)

    sim.run(0.5, each)
    assert sim.command(176, 1, 6, 0).result == ACCEPTED
    assert sim.wait("HEARTBEAT", lambda m: m.custom_mode == OFFBOARD, each=each).base_mode == flags | ARMED
    assert sim.command(21).result == ACCEPTED
    assert sim.wait("HEARTBEAT", lambda m: m.custom_mode == LAND).base_mode == flags | ARMED
    sim.wait("HEARTBEAT", lambda m: m.base_mode == flags, timeout_s=20)  # landed, disarmed itself


def _two_links_with_tlog(tmp_path: Path):
    mavutil = pymav.mavutil()
    clients = [
        mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=255, source_component=190 + i)
        for i in range(2)
    ]
    vehicle = Vehicle(CONSISTENT)
    urls = [f"udpout:127.0.0.1:{c.port.getsockname()[1]}" for c in clients]
    tlog = Tlog(tmp_path / "run.tlog")
    ap = Autopilot(vehicle, urls, taps=(tlog,))
    ap.start()
    return vehicle, ap, tlog, clients, live_loop(LockstepClock(), vehicle, ap)


def test_tlog_with_two_links_holds_each_frame_once_and_mavsummarize_sees_the_flight(tmp_path):
    vehicle, ap, tlog, clients, loop = _two_links_with_tlog(tmp_path)
    try:
        got = [[], []]

        def run(ticks: int) -> None:
            for _ in range(ticks // 20):
                loop.run(20)
                for i, c in enumerate(clients):
                    while (m := c.recv_match(blocking=False)) is not None:
                        got[i].append(m)

        run(100)
        vehicle.fly_scenario()  # armed, OFFBOARD on the config's setpoint
        run(3000)
        # A request on link 2 only: its answer goes to link 2 only, and is logged too.
        clients[1].mav.param_request_read_send(1, 1, b"VEH_MASS", -1)
        run(200)
        t_end = vehicle.t
    finally:
        ap.close()
        tlog.close()
        for c in clients:
            c.close()
    heartbeats = [[m for m in g if m.get_type() == "HEARTBEAT"] for g in got]
    assert len(heartbeats[0]) == len(heartbeats[1]) == math.floor(t_end) + 1  # one a simulated second
    assert not [m for m in got[0] if m.get_type() == "PARAM_VALUE"]
    log = mavutil_read(tmp_path / "run.tlog")
    out = [m for m in log if m.get_srcSystem() == 1]
    assert len([m for m in out if m.get_type() == "HEARTBEAT"]) == len(heartbeats[0])  # not twice
    assert len([m for m in out if m.get_type() == "PARAM_VALUE" and m.param_id == "VEH_MASS"]) == 1
    assert len([m for m in log if m.get_type() == "PARAM_REQUEST_READ"]) == 1  # received, logged once
    per_type = {}
    for m in out:
        per_type[m.get_type()] = per_type.get(m.get_type(), 0) + 1
    for mtype in ("ATTITUDE", "LOCAL_POSITION_NED", "SYS_STATUS"):
        assert per_type[mtype] == len([m for m in got[0] if m.get_type() == mtype]), mtype
    assert all(a.get_seq() != b.get_seq() or a.get_type() != b.get_type() for a, b in itertools.pairwise(out))
    summary = _mavsummarize(tmp_path / "run.tlog")
    assert "Autonomous sections: 1" in summary, summary


def mavutil_read(path: Path) -> list:
    """Every message of a tlog, read by pymavlink's own tlog reader."""
    log = pymav.mavutil().mavlink_connection(str(path))
    out = []
    while (m := log.recv_match()) is not None:
        assert m.get_type() != "BAD_DATA", m
        out.append(m)
    return out


def _mavsummarize(path: Path) -> str:
    import subprocess
    import sys

    import pymavlink

    script = Path(pymavlink.__file__).parent / "tools" / "mavsummarize.py"
    r = subprocess.run(
        [sys.executable, str(script), "--dialect", "common", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    return r.stdout
