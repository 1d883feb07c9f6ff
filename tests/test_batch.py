"""batch == sequential, bit for bit, vehicle by vehicle (the cases are in batch_cases.py).

Both fly the same compiled tick (vfc.core.entry.fly_vehicle), so this holds by construction; the cases
check it anyway, with the metrics accumulator against flight_metrics. (The numpy batch this replaced
needed numpy's CPU dispatch held at its baseline for it; the compiled core calls libm like `math`.)
"""

from __future__ import annotations

from batch_cases import *  # noqa: F403  (the cases themselves)
