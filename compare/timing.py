"""Wall time of a call, the same way for `compare run`, `compare convergence` and the
benchmarks."""
from __future__ import annotations

import statistics
import time as _time

__all__ = ["timed", "median_wall"]


def timed(fn, repeats: int = 1):
    """(median wall time of `repeats` calls of fn(), the last call's result). The first call of
    a process, which loads compiled code, should come before: the callers make one untimed
    call first."""
    walls, out = [], None
    for _ in range(max(1, int(repeats))):
        t0 = _time.perf_counter()
        out = fn()
        walls.append(_time.perf_counter() - t0)
    return float(statistics.median(walls)), out


def median_wall(fn, repeats: int = 1) -> float:
    """The median wall time of `repeats` calls of fn()."""
    return timed(fn, repeats)[0]
