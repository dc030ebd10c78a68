"""A stop asked by a signal (the command line's Ctrl-C or SIGTERM), recorded as well as raised.

The command line's handlers raise KeyboardInterrupt wherever the main thread is. When that is
inside numba's dispatch of a compiled function (the first call of a kernel, or its return),
the exception can be lost: cleared by the dispatcher's C code, so that the run goes on as if
nothing had happened, or turned into "SystemError: ... returned a result with an exception
set". CI met both (a SIGTERM 2 s into the fem2d stage with a cold numba cache: exit 0 after a
finished run, or exit 1 with that SystemError). So the handler also records the signal here:
the solvers check it at their safe points (fem2d at the start of each step) and raise
KeyboardInterrupt there, and `is_interrupt` recognises the SystemError for what it is.
"""
from __future__ import annotations

__all__ = ["record", "clear", "pending", "check", "is_interrupt"]

_PENDING = [None]


def record(signum) -> None:
    """A signal asked the work to stop (called by the signal handler, before it raises)."""
    _PENDING[0] = signum


def clear() -> None:
    _PENDING[0] = None


def pending():
    """The signal number that asked to stop and was not acted on yet, or None."""
    return _PENDING[0]


def check() -> None:
    """Raise KeyboardInterrupt if a stop was asked (a safe point of a solver)."""
    if _PENDING[0] is not None:
        raise KeyboardInterrupt


def is_interrupt(exc: BaseException) -> bool:
    """A KeyboardInterrupt, or an exception caused by one (numba's SystemError)."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False
