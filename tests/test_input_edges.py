"""Bad input at the CLI and plant edges: one clear line and exit 2, or a refusal; never NaN in the plant."""

import math
import subprocess
import sys
from pathlib import Path

import pytest

from vfc import config
from vfc.errors import NonFiniteInput
from vfc.plant.dynamics import Plant, PlantParams
from vfc.plant.state import Disturbance, State

ROOT = Path(__file__).resolve().parents[1]
CFG = ROOT / "configs" / "consistent.toml"


def vfc(*args):
    return subprocess.run([sys.executable, "-m", "vfc", *args], capture_output=True, text=True, timeout=60)


def one_line_exit_2(proc):
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-300:])
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("d", ["nan", "inf"])
def test_non_finite_duration_exits_2(tmp_path, d):
    proc = vfc("sim", "--config", str(CFG), "--out", str(tmp_path / "o"), "--duration", d, "--no-plots")
    one_line_exit_2(proc)
    assert not (tmp_path / "o").exists()


def test_non_utf8_config_exits_2(tmp_path):
    p = tmp_path / "bin.toml"
    p.write_bytes(b"[vehicle]\nmass = 0.6\xff\n")
    one_line_exit_2(vfc("sim", "--config", str(p), "--out", str(tmp_path / "o")))


def test_config_that_is_a_directory_exits_2(tmp_path):
    one_line_exit_2(vfc("sim", "--config", str(tmp_path), "--out", str(tmp_path / "o")))


def test_out_that_is_a_file_exits_2(tmp_path):
    (tmp_path / "afile").write_text("")
    one_line_exit_2(vfc("sim", "--config", str(CFG), "--out", str(tmp_path / "afile"), "--duration", "0.1"))


def _plant():
    cfg = config.load(CFG)
    p = PlantParams.from_config(cfg)
    w = p.hover_speed()
    return p, Plant(p, State((0.0, 0.0, 1.0), (0.0,) * 3, (0.0,) * 3, (0.0,) * 3, (w,) * 4))


def test_plant_applied_torque_stays_in_bounds_for_a_nan_command():
    p, plant = _plant()
    plant.step((math.nan, p.hover_torque(), p.hover_torque(), p.hover_torque()), 0.001)
    assert all(p.tau_b <= t <= p.tau_h for t in plant.tau_applied), plant.tau_applied
    assert plant.lost_at is None


def test_plant_rejects_a_nan_disturbance_instead_of_losing_the_vehicle():
    p, plant = _plant()
    with pytest.raises(NonFiniteInput):
        plant.set_disturbance(Disturbance(force_enu_n=(math.nan, 0.0, 0.0)))
    plant.step((p.hover_torque(),) * 4, 0.001)
    assert plant.lost_at is None and plant.disturbance.force_enu_n == (0.0, 0.0, 0.0)


def test_cross_field_errors_name_the_key(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[position]\nm = 5\nn = 3\n")
    proc = vfc("sim", "--config", str(p), "--out", str(tmp_path / "o"))
    one_line_exit_2(proc)
    assert "position.m" in proc.stderr and str(p) in proc.stderr
    p.write_text("[scenario]\ntau_h = 0.1\ntau_b = 0.2\n")
    proc = vfc("sim", "--config", str(p), "--out", str(tmp_path / "o"))
    one_line_exit_2(proc)
    assert "scenario.tau_b" in proc.stderr
