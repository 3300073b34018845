"""Working memory: leaky integration of attended features, giving them temporal persistence."""

from __future__ import annotations

import numpy as np

from .params import AgentParams

__all__ = ["WorkingMemory"]


class WorkingMemory:
    """WM_t = bsum(WM_{t-1} (1 - decay), attended_t).

    The attended feature enters at full strength (the bounded sum of anything with 1 is 1), the
    rest fades; values below a floor are dropped so the vector stays sparse, which keeps every
    match against the model cheap.
    """

    def __init__(self, capacity: int, params: AgentParams) -> None:
        """Starts empty, with room for `capacity` features."""
        self.keep = 1.0 - params.working_memory_decay
        self.floor = params.working_memory_floor
        self.vector = np.zeros(capacity)

    def update(self, attended: int, n: int) -> None:
        """Fades the memory of the first `n` features and integrates the attended one."""
        v = self.vector[:n]
        v *= self.keep
        np.multiply(v, v >= self.floor, out=v)
        v[attended] = 1.0

    def feed_back(self, index: int) -> None:
        """Records an executed action at full strength, so it becomes part of the next cause."""
        self.vector[index] = 1.0
