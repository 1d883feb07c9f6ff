"""The whole `vfc montecarlo` job: sample, fly, write runs.csv, summary.json and the plots."""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Sequence
from pathlib import Path

from vfc import strictjson
from vfc.config import Config
from vfc.montecarlo.output import write_plots, write_runs_csv
from vfc.montecarlo.running import Progress, run
from vfc.montecarlo.sampling import VarySpec, nominal_model, sample
from vfc.montecarlo.summary import summarize


def main_run(
    base: Config,
    specs: Sequence[VarySpec],
    n: int,
    seed: int,
    out: Path,
    duration: float | None = None,
    *,
    chunk: int = 1000,
    workers: int = 1,
    client=None,
    plots: bool = True,
    pair=None,
    show_progress: bool = True,
    model: str = "true",
) -> dict:
    """The whole `vfc montecarlo` job; returns the summary. model 'true': each controller is built from
    its drawn vehicle (it knows the vehicle); 'nominal': from `base` (a model error, see nominal_model)."""
    if model not in ("true", "nominal"):
        raise ValueError(f"model {model!r}: 'true' or 'nominal'")
    cfgs, sampled = sample(base, specs, n, seed)
    models = [nominal_model(c, base) for c in cfgs] if model == "nominal" else None
    dur = base.sim.duration if duration is None else duration
    steps = round(dur / base.sim.dt)
    prog = Progress(n, enabled=show_progress and n * steps >= 200_000)
    res = run(cfgs, duration, chunk=chunk, workers=workers, client=client, progress=prog, models=models)
    out.mkdir(parents=True, exist_ok=True)
    write_runs_csv(out / "runs.csv", sampled, res)
    meta = {
        "config": base.source,
        "controller": base.control.controller.value,
        "shape": base.scenario.shape,
        "seed": seed,
        "model": model,
        "duration_s": dur,
        "pulse_s": base.scenario.pulse_time,
        "pulse_end_s": base.scenario.pulse_time + base.scenario.pulse_duration,
        "vary": [dataclasses.asdict(s) for s in specs],
    }
    summary = summarize(res, meta)
    files: list = []
    if plots:
        try:
            files = write_plots(out, sampled, res, pair)
        except ImportError:
            print("vfc montecarlo: matplotlib is not installed (extra 'plot'): no plots", file=sys.stderr)
    summary["plots"] = files
    (out / "summary.json").write_text(strictjson.dumps(summary))
    return summary
