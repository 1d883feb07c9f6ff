"""First closed-loop check: the consistent preset meets Table 3 (more tests in the other files)."""

from pathlib import Path

from vfc import config
from vfc.metrics import flight_metrics
from vfc.sim import simulate

ROOT = Path(__file__).resolve().parents[1]


def test_consistent_meets_table3():
    cfg = config.load(ROOT / "configs" / "consistent.toml")
    r = simulate(cfg)
    cols = {n: r.column(n) for n in r.columns}
    m = flight_metrics(cols, cfg.scenario.pulse_time, cfg.scenario.tau_h, cfg.scenario.tau_b)
    assert m["pass"], m["table3"]
