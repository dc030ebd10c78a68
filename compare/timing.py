"""Wall time of a call, the same way for `compare run` and `compare convergence`."""
from __future__ import annotations

import time as _time

__all__ = ["median_wall"]


def median_wall(fn, repeats: int = 1) -> float:
    """The median wall time of `repeats` calls of fn() (the first call of a process, which loads
    compiled code, should come before: the callers make one untimed call first)."""
    walls = []
    for _ in range(max(1, int(repeats))):
        t0 = _time.perf_counter()
        fn()
        walls.append(_time.perf_counter() - t0)
    walls.sort()
    return walls[len(walls) // 2]
