"""Entry point of the reproduction study: run both parts, write the files, update the document."""

from __future__ import annotations

import csv
import json
import re
import time
from pathlib import Path
from typing import Any

from ground.study.flights import (
    run_jobs,
)
from ground.study.notes import (
    analytic_notes,
    hover_hold_note,
    notes_jobs,
    notes_markdown,
    rotor_step_notes,
)
from ground.study.sweep import (
    SWEEP_FIELDS,
    flight_plots,
    sweep_jobs,
    sweep_markdown,
    sweep_plot,
)

# ----------------------------------------------------------------------------------------------------
# Entry point


def _write_csv(path: Path, rows: list[dict[str, Any]], fields: tuple[str, ...]) -> None:
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(fields), extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in fields})


def update_doc(doc: Path, blocks: dict[str, str]) -> list[str]:
    """Replace each <!-- study:NAME --> ... <!-- /study:NAME --> block; returns the names replaced."""
    if not doc.is_file():
        return []
    text = doc.read_text()
    done = []
    for name, body in blocks.items():
        pat = re.compile(rf"(<!-- study:{re.escape(name)} -->\n).*?(<!-- /study:{re.escape(name)} -->)", re.S)
        if pat.search(text):
            text = pat.sub(lambda m, body=body: m.group(1) + body + m.group(2), text)
            done.append(name)
    doc.write_text(text)
    return done


def main(out: Path, quick: bool, workers: int, part: str, doc: Path | None) -> int:
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    blocks: dict[str, str] = {}
    if part in ("all", "sweep"):
        rows = run_jobs(sweep_jobs(quick), workers)
        _write_csv(out / "sweep.csv", rows, SWEEP_FIELDS)
        md = sweep_markdown(rows)
        (out / "sweep.md").write_text(md)
        blocks["sweep"] = md
        try:
            sweep_plot(rows, out / "sweep.png")
            flight_plots(out)
        except ImportError:
            print("ground sweep: matplotlib missing (extra 'plot'): no PNGs")
        print(f"ground sweep: {len(rows)} flights, {time.perf_counter() - t0:.0f} s; wrote {out}/sweep.*")
    if part in ("all", "notes"):
        t1 = time.perf_counter()
        flights = run_jobs(notes_jobs(quick), workers)
        an = analytic_notes()
        an["rotor_steps"] = rotor_step_notes()
        an["hover_hold"] = hover_hold_note()
        (out / "notes.json").write_text(
            json.dumps({"analytic": an, "flights": flights}, indent=1, default=str) + "\n"
        )
        md = notes_markdown(flights, an)
        (out / "notes.md").write_text(md)
        blocks["notes"] = md
        print(
            f"ground sweep: notes, {len(flights)} flights, {time.perf_counter() - t1:.0f} s; "
            f"wrote {out}/notes.*"
        )
    if doc is not None and not quick:
        done = update_doc(doc, blocks)
        if done:
            print(f"ground sweep: updated {', '.join(done)} in {doc}")
    print(f"ground sweep: done in {time.perf_counter() - t0:.0f} s")
    return 0
