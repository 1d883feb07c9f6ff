"""`ground`: ground-station commands. `ground metrics DIR` recomputes Table 3 from a telemetry.csv."""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path


def _metrics(args: argparse.Namespace) -> int:
    from vfc.metrics import flight_metrics

    path = Path(args.dir) / "telemetry.csv"
    if not path.is_file():
        print(f"ground: {path}: no telemetry.csv there", file=sys.stderr)
        return 2
    with path.open() as fh:
        rows = list(csv.reader(fh))
    head, body = rows[0], rows[1:]
    cols = {h: [float(r[i]) for r in body] for i, h in enumerate(head)}
    m = flight_metrics(cols, args.pulse_time, args.tau_h, args.tau_b)
    json.dump(m, sys.stdout, indent=2)
    print()
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="ground", description="Ground-station tools for vfc.")
    sub = ap.add_subparsers(dest="command", required=True)
    m = sub.add_parser("metrics", help="Table 3 metrics from DIR/telemetry.csv")
    m.add_argument("dir")
    m.add_argument("--pulse-time", type=float, default=5.0)
    m.add_argument("--tau-h", type=float, default=0.1)
    m.add_argument("--tau-b", type=float, default=0.0)
    m.set_defaults(func=_metrics)
    args = ap.parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    raise SystemExit(main())
