"""N vehicles at once as numpy arrays: the plant, the cascade and the metrics of the float path, mirrored.

Each vehicle's column is bit-for-bit what `vfc.sim.simulate` gives for its config (tests/test_batch.py).
"""

from vfc.batch.sim import BatchResult, simulate_batch

__all__ = ["BatchResult", "simulate_batch"]
