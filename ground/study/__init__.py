"""The reproduction study behind docs/paper-reproduction.md (issue 2, item 6).

`ground sweep --out docs/figures` runs two parts and writes everything the document quotes:

* sweep: the presets (`paper`, `paper+jr` = paper with j_r = 2.3e-5, `consistent`) over a grid of the
  motor torque bound tau_h and the pulse size; sweep.csv, sweep.md, sweep.png, flights.png, torques.png.
* notes: one measurement per PAPER-NOTES point that has a number (notes.json, notes.md).

It then rewrites the blocks between `<!-- study:NAME -->` and `<!-- /study:NAME -->` in
docs/paper-reproduction.md with the fresh tables, so the document cannot drift from the code.
Only public pieces of vfc are used (config, simulate, flight_metrics, Plant, Cascade and the pure
control-law functions); the ablations of gaps 7 and 8 use the config switches control.feedforward
(CTL_FF) and control.allocation (CTL_ALLOC = clip).
"""

from ground.study.run import main

__all__ = ["main"]
