"""Loop statistics: real-time factor, late ticks and the worst lateness, in wall seconds."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(slots=True)
class LoopStats:
    """Accumulated by the loop; `late_ticks` counts ticks that started more than one tick period late."""

    ticks: int = 0
    sim_s: float = 0.0
    wall_s: float = 0.0
    late_ticks: int = 0
    worst_late_s: float = 0.0
    resyncs: int = 0

    @property
    def rtf(self) -> float:
        """Real-time factor: simulated seconds per wall second."""
        return self.sim_s / self.wall_s if self.wall_s > 0.0 else 0.0

    def line(self) -> str:
        return (
            f"sim {self.sim_s:.3f} s in {self.wall_s:.3f} s wall, real-time factor {self.rtf:.2f}, "
            f"{self.ticks} ticks, {self.late_ticks} late, worst lateness {self.worst_late_s * 1e3:.2f} ms"
            + (f", {self.resyncs} resyncs" if self.resyncs else "")
        )
