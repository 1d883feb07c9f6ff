"""The runtime shell: clocks (wall, fast, lockstep), the fixed-rate loop with integer rate dividers, and
its statistics (real-time factor, late ticks, worst lateness). Simulated time is the truth; the clock only
decides when a tick may run.
"""
