"""What a user typing `vfc` and `ground` commands meets: one line of error and a non-zero exit, never a
traceback, and refusals before anything waits. The real CLIs in fresh interpreters; Zenoh and UDP on
127.0.0.1 only (an unresolvable address is one that fails without asking any name server)."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import uuid
from pathlib import Path

import pytest

from ground.bus import GroundBus, wait_for
from vfc.bus.testing import free_tcp_port
from vfc.bus.zenoh_backend import BusConfig
from vfc.cliparse import EXIT_BROKEN_PIPE

ROOT = Path(__file__).resolve().parents[1]
CFG = str(ROOT / "configs" / "consistent.toml")


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, (str(ROOT), env.get("PYTHONPATH"))))
    return env


def cli(prog: str, *args: str, timeout: float = 60.0, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", prog, *args], capture_output=True, text=True, env=_env(),
                          timeout=timeout, cwd=cwd)  # fmt: skip


def one_line(proc: subprocess.CompletedProcess, code: int = 2) -> str:
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == code and len(lines) == 1, (proc.returncode, proc.stderr)
    return lines[0]


# ---- numbers that mean nothing, refused before anything runs or waits ----------------------------
@pytest.mark.parametrize(
    ("prog", "args", "option"),
    [
        ("vfc", ("sim", "--config", CFG, "--out", "o", "--duration", "0"), "--duration 0"),
        ("vfc", ("montecarlo", "--config", CFG, "--n", "2", "--out", "o", "--duration", "0"), "--duration 0"),
        ("vfc", ("run", "--config", CFG, "--speed", "inf", "--duration", "0"), "--speed inf"),
        ("vfc", ("run", "--config", CFG, "--zenoh-state-rate", "0", "--duration", "0"), "--zenoh-state-rate"),
        ("vfc", ("montecarlo", "--config", CFG, "--n", "2", "--out", "o", "--local-cluster", "-1"),
         "--local-cluster -1"),
        ("vfc", ("montecarlo", "--config", CFG, "--n", "2", "--out", "o", "--map", "A,B"), "--map A,B"),
        ("vfc", ("swarm", "--config", CFG, "--count", "2", "--speed", "0"), "--speed 0"),
        ("ground", ("fly", "--timeout", "-1", "step"), "--timeout -1"),
        ("ground", ("fly", "circle", "--radius", "nan"), "--radius nan"),
        ("ground", ("fly", "square", "--speed", "0"), "--speed 0"),
        ("ground", ("disturb", "force", "--duration", "0"), "--duration 0"),
        ("ground", ("record", "--out", "o", "--duration", "-5"), "--duration -5"),
        ("ground", ("demo", "--speed", "-3"), "--speed -3"),
        ("ground", ("sweep", "--jobs", "0"), "--jobs 0"),
        ("ground", ("swarm", "formation", "--count", "0"), "--count 0"),
    ],
)
def test_a_meaningless_number_is_one_line_exit_2(tmp_path, prog, args, option):
    line = one_line(cli(prog, *args, cwd=tmp_path))
    assert option in line and line.startswith(f"{prog}"), line
    assert not (tmp_path / "o").exists()  # refused before anything was written


def test_missing_config_is_named_without_noise(tmp_path):
    line = one_line(cli("vfc", "sim", "--config", "configs/nope.toml", "--out", "o", cwd=tmp_path))
    assert line == "vfc: configs/nope.toml: file not found"


def test_inputs_are_checked_before_waiting_for_a_vehicle(tmp_path):
    """`--timeout 30`: had it waited for a vehicle first, it would say 'no vehicle heartbeat', after 30 s."""
    line = one_line(cli("ground", "fly", "--timeout", "30", "csv", "nope.csv", cwd=tmp_path))
    assert line == "ground fly: nope.csv: file not found"
    line = one_line(cli("ground", "fly", "--timeout", "30", "csv", str(tmp_path), cwd=tmp_path))
    assert "cannot be read" in line
    (tmp_path / "afile").write_text("")
    line = one_line(cli("ground", "record", "--timeout", "30", "--out", "afile", cwd=tmp_path))
    assert "--out afile: cannot create the folder" in line
    line = one_line(cli("ground", "mission", "download", "no/such/x.plan", "--timeout", "30", cwd=tmp_path))
    assert "no/such" in line
    line = one_line(cli("vfc", "montecarlo", "--config", CFG, "--n", "2", "--out", "afile/o", cwd=tmp_path))
    assert "--out afile/o: cannot create the folder" in line


# ---- parse errors: in the usage of the subcommand typed ---------------------------------------------
@pytest.mark.parametrize(
    ("prog", "args", "usage"),
    [
        ("ground", ("fly", "square", "--side", "2", "--bogus"), "usage: ground fly square"),
        ("ground", ("disturb", "force", "--fx", "1", "--bogus"), "usage: ground disturb force"),
        ("vfc", ("sim", "--config", CFG, "--out", "o", "--bogus"), "usage: vfc sim"),
    ],
)
def test_a_parse_error_shows_the_usage_of_the_subcommand_typed(tmp_path, prog, args, usage):
    proc = cli(prog, *args, cwd=tmp_path)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert lines[0].startswith(usage), proc.stderr
    assert lines[-1] == f"{usage.removeprefix('usage: ')}: error: unrecognized arguments: --bogus"


# ---- a reader that goes away --------------------------------------------------------------------------
@pytest.mark.parametrize("args", [("vfc", "params"), ("vfc", "params", "--markdown")])
def test_a_closed_stdout_ends_quietly(args):
    """`vfc params | head -1`: the reader is gone before the table is written."""
    proc = subprocess.Popen([sys.executable, "-m", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=_env())  # fmt: skip
    proc.stdout.close()
    err = proc.stderr.read()
    assert proc.wait(60) == EXIT_BROKEN_PIPE and err == "", err


# ---- addresses --------------------------------------------------------------------------------------
@pytest.mark.parametrize("host", ["a..b", "::1"])  # not a host name; not an IPv4 address (no DNS asked)
def test_an_unresolvable_link_address_is_one_line_exit_2(host):
    line = one_line(cli("vfc", "run", "--config", CFG, "--api", "none", "--gcs", f"udpout:{host}:14550",
                        "--duration", "1"))  # fmt: skip
    assert line.startswith(f"vfc: link 'udpout:{host}:14550': cannot resolve"), line


def test_a_tcp_link_nobody_listens_on_is_one_line_exit_2():
    """pymavlink's own retry prints ("... sleeping") do not reach the user: one line, stdout empty."""
    port = free_tcp_port()  # nobody listens there
    gcs = f"tcp:127.0.0.1:{port}"
    proc = cli("vfc", "run", "--config", CFG, "--api", "none", "--gcs", gcs, "--duration", "1")
    line = one_line(proc)
    assert line.startswith(f"vfc: link 'tcp:127.0.0.1:{port}':") and "refused" in line, line
    assert proc.stdout == ""


@pytest.mark.parametrize("host", ["a..b"])
def test_a_ground_tool_with_an_unresolvable_vehicle_address_is_one_line_at_once(host):
    """Not a wait for a heartbeat that cannot come: the name is resolved before anything is sent."""
    line = one_line(cli("ground", "fly", "--connect", f"udpout:{host}:14550", "--timeout", "30", "step",
                        "--dx", "1"), code=1)  # fmt: skip
    assert f"cannot resolve '{host}'" in line, line


def test_a_link_named_by_host_name_sends_to_its_address():
    """Resolved once at start, the name reaches the address it resolves to."""
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(30.0)
    try:
        port = rx.getsockname()[1]
        proc = subprocess.Popen([sys.executable, "-m", "vfc", "run", "--config", CFG, "--api", "none",
                                 "--gcs", f"udpout:localhost:{port}", "--duration", "3", "--log", "warning"],
                                env=_env(), stderr=subprocess.PIPE, text=True)  # fmt: skip
        data, _ = rx.recvfrom(65535)
        assert data[:1] == b"\xfd"  # a MAVLink 2 frame
        assert proc.wait(60) == 0, proc.stderr.read()
    finally:
        rx.close()


# ---- Zenoh: a dead router is an error, not an empty swarm -------------------------------------------
@pytest.mark.parametrize("args", [("list",), ("formation",), ("disturb", "force", "pulse_fx=1")])
def test_a_dead_router_is_one_line_naming_it(args):
    ep = f"tcp/127.0.0.1:{free_tcp_port()}"  # nobody listens there
    line = one_line(cli("ground", "swarm", *args, "--zenoh-connect", ep))
    assert line.startswith(f"ground swarm {args[0]}: zenoh: {ep}: cannot open the session"), line
    assert " at /" not in line and ".rs:" not in line  # no Rust source path


def test_formation_no_arm_flies_armed_vehicles_and_refuses_disarmed_ones():
    """--no-arm: an armed vehicle hovering in Hold is switched to OFFBOARD and flies to its place; a
    disarmed one is an error at once, not a formation that never moves."""
    ep = f"tcp/127.0.0.1:{free_tcp_port()}"
    ns = f"t{uuid.uuid4().hex[:8]}"
    vehicle = subprocess.Popen([sys.executable, "-m", "vfc", "run", "--config", CFG, "--gcs", "none", "--api",
                                "none", "--zenoh-listen", ep, "--zenoh-namespace", ns, "--log", "warning"],
                               env=_env(), stderr=subprocess.DEVNULL)  # fmt: skip
    zargs = ("--zenoh-connect", ep, "--zenoh-namespace", ns)
    try:
        with GroundBus(BusConfig(connect=(ep,), namespace=ns)) as g:
            wait_for(lambda: 1 in g.alive(0.5), 30.0, "the vehicle's token")
            line = one_line(cli("ground", "swarm", "formation", "--no-arm", *zargs), code=1)
            assert "sysid 1 is disarmed, and --no-arm was given" in line
            cache = g.subscribe_state()
            wait_for(lambda: 1 in cache.snapshot(), 10.0, "state")
            g.action(1, "arm")
            wait_for(lambda: cache.snapshot()[1].armed, 10.0, "armed")
            g.action(1, "takeoff")

            def hovering() -> bool:
                r = cache.snapshot()[1]
                return r.mode_name == "hold" and r.pos_enu_m[2] > 2.0

            wait_for(hovering, 40.0, "hovering in Hold after the take-off")
            modes: list[str] = []
            g.subscribe_state(1, lambda r: modes.append(r.mode_name))
            proc = cli("ground", "swarm", "formation", "--no-arm", "--alt", "1.5", "--timeout", "40", *zargs)
            assert proc.returncode == 0, proc.stderr
            assert "offboard" in modes
            r = cache.snapshot()[1]
            assert r.armed and abs(r.pos_enu_m[2] - 1.5) < 0.2, r
    finally:
        vehicle.terminate()
        vehicle.wait(20)


def test_a_params_file_in_a_missing_folder_is_refused_at_start(tmp_path):
    """--params saves every accepted change: a folder that is not there would lose them, so say it now."""
    missing = tmp_path / "nope" / "vehicle1.toml"
    line = one_line(cli("vfc", "run", "--config", CFG, "--gcs", "none", "--api", "none", "--params",
                        str(missing), "--duration", "1"))  # fmt: skip
    assert line == f"vfc: --params {missing}: its folder {missing.parent} does not exist", line
