"""The composition root: `vfc sim`, `vfc params`. Builds config, plant and controller and passes them in."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from vfc.errors import VfcError


def _sim(args: argparse.Namespace) -> int:
    from vfc import config
    from vfc.metrics import flight_metrics
    from vfc.sim import simulate

    cfg = config.load(args.config)
    if args.duration is not None and args.duration < 0:
        raise VfcError(f"--duration {args.duration}: must be zero or more seconds")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    result = simulate(cfg, args.duration)
    result.write_csv(out / "telemetry.csv")
    wall = time.perf_counter() - t0
    cols = {name: result.column(name) for name in result.columns}
    s = cfg.scenario
    metrics = flight_metrics(cols, s.pulse_time, s.tau_h, s.tau_b)
    metrics["config"] = cfg.source
    metrics["nonfinite_ticks"] = result.nonfinite_ticks
    metrics["lost_at_s"] = result.lost_at_s
    if result.lost_at_s is not None:
        metrics["pass"] = False
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    sim_s = result.rows[-1][0] if result.rows else 0.0
    print(
        f"vfc sim: {sim_s:.3f} s simulated in {wall:.3f} s (real-time factor {sim_s / wall:.1f}); "
        f"Table 3 {'met' if metrics['pass'] else 'NOT met'}; wrote {out}/telemetry.csv, metrics.json"
    )
    if not args.no_plots:
        from vfc.report import report_markdown, write_plots

        try:
            plots = write_plots(result, metrics, out)
        except ImportError:
            plots = []
            print(
                "vfc sim: matplotlib is not installed (extra 'plot'): report without plots", file=sys.stderr
            )
        (out / "report.md").write_text(report_markdown(metrics, cfg.source, plots))
        print(f"vfc sim: wrote {out}/report.md" + (f" and {len(plots)} plots" if plots else ""))
    return 0


def _params(args: argparse.Namespace) -> int:
    from vfc import config

    if args.markdown:
        sys.stdout.write(config.markdown_table())
    else:
        for p in config.PARAMS:
            print(f"{p.name:16s} {p.section}.{p.key} = {p.default!r} ({p.allowed()})")
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="vfc", description="A MAVLink-speaking virtual flight controller.")
    sub = ap.add_subparsers(dest="command", required=True)
    sim = sub.add_parser("sim", help="fly the config's scenario offline and write telemetry, metrics, report")
    sim.add_argument("--config", required=True, help="TOML config, e.g. configs/consistent.toml")
    sim.add_argument("--out", required=True, help="output folder (created if missing)")
    sim.add_argument("--duration", type=float, default=None, help="seconds (default: the config's)")
    sim.add_argument("--no-plots", action="store_true", help="skip plots and report.md")
    sim.set_defaults(func=_sim)
    par = sub.add_parser("params", help="list the parameter table")
    par.add_argument("--markdown", action="store_true", help="as a Markdown table")
    par.set_defaults(func=_params)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except VfcError as exc:
        print(f"vfc: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("vfc: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
