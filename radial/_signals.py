"""A stop asked by a signal (the command line's Ctrl-C or SIGTERM), recorded as well as raised.

The command line's handlers raise KeyboardInterrupt wherever the main thread is. When that is
inside numba's dispatch of a compiled function (the first call of a kernel, or its return),
the exception can be lost: cleared by the dispatcher's C code, so that the run goes on as if
nothing had happened, or turned into "SystemError: ... returned a result with an exception
set". CI met both (a SIGTERM 2 s into the fem2d stage with a cold numba cache: exit 0 after a
finished run, or exit 1 with that SystemError). So the handler also records the signal here:
the solvers check it at their safe points (fem2d at the start of each step) and raise
KeyboardInterrupt there, and `is_interrupt` recognises the SystemError for what it is.

A third form, with a cold cache: the KeyboardInterrupt lands in llvmlite's object-cache
callback (Python reports it as unraisable and goes on), the library is left without its object
code, and numba's cache save then raises "RuntimeError: no compiled object yet for <Library
...>", an exception with no KeyboardInterrupt in its chain (CI, 2026-12-18: a Ctrl-C 1.2 s into
a pool sweep, while the main process compiled the kernels; 2 tries in 16 by
scripts/cold_interrupts.py). So once a stop is recorded, any exception is taken as its
consequence: the user asked to stop, and the command stops as asked.
"""
from __future__ import annotations

__all__ = ["record", "clear", "acted", "pending", "check", "is_interrupt", "hold", "release", "held"]

_PENDING = [None]
_HOLD = [0, False]        # depth of the clean-ups that must finish; a signal came during them


def record(signum) -> None:
    """A signal asked the work to stop (called by the signal handler, before it raises)."""
    _PENDING[0] = signum


def clear() -> None:
    _PENDING[0] = None
    _HOLD[:] = [0, False]


def acted() -> None:
    """The recorded stop has been acted on (fem2d returned its result up to the stop, and the
    caller writes it and says so): errors after this are errors again, not the stop."""
    _PENDING[0] = None


def hold() -> None:
    """A clean-up that must finish starts (compare.outputs.signals_held): a signal that comes
    now is recorded and acted on at its end, not raised inside it."""
    if _HOLD[0] == 0:
        _HOLD[1] = False       # a mark left by an earlier block (a race in its release) is not this one's
    _HOLD[0] += 1


def held() -> bool:
    """Inside such a clean-up (the handler then records the signal and returns); marks that
    a signal came."""
    if _HOLD[0] > 0:
        _HOLD[1] = True
        return True
    return False


def release() -> bool:
    """The clean-up is done; True if it was the outermost and a signal came during it."""
    _HOLD[0] = max(_HOLD[0] - 1, 0)
    if _HOLD[0] == 0 and _HOLD[1]:
        _HOLD[1] = False
        return True
    return False


def pending():
    """The signal number that asked to stop and was not acted on yet, or None."""
    return _PENDING[0]


def check() -> None:
    """Raise KeyboardInterrupt if a stop was asked (a safe point of a solver)."""
    if _PENDING[0] is not None:
        raise KeyboardInterrupt


def is_interrupt(exc: BaseException) -> bool:
    """A KeyboardInterrupt, an exception caused by one (numba's SystemError), or any exception
    raised while a stop is recorded (numba's RuntimeError of a half-compiled library)."""
    if _PENDING[0] is not None:
        return True
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False
