"""N vehicles at once: the compiled flight core (vfc.core) over every vehicle, each row scored for
Table 3 as it is flown (vfc.core.scoring), the scores turned into metrics by metrics.py. Each vehicle
flies the same compiled tick as `vfc.sim.simulate` (tests/test_batch.py checks batch == sequential
anyway)."""

from vfc.batch.sim import BatchResult, simulate_batch

__all__ = ["BatchResult", "simulate_batch"]
