"""N vehicles at once: the compiled flight core (vfc.core) over every vehicle, and the Table 3 metrics
accumulated online (metrics.py). Each vehicle flies the same compiled tick as `vfc.sim.simulate`
(tests/test_batch.py checks batch == sequential anyway)."""

from vfc.batch.sim import BatchResult, simulate_batch

__all__ = ["BatchResult", "simulate_batch"]
