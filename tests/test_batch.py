"""batch == sequential, bit for bit, vehicle by vehicle (the cases are in batch_cases.py).

The flights are the same compiled tick (vfc.core.entry.fly_vehicle) either way, so their telemetry is
equal by construction; the batch's Table 3 scoring is compiled too (vfc.core.scoring, libm's cos as
`math` calls it) and its peak tilt is math.acos, so the metrics equal flight_metrics and
arrival_metrics exactly, with numpy's CPU dispatch as it is.
"""

from __future__ import annotations

from batch_cases import *  # noqa: F403  (the cases themselves, run here)
