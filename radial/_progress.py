"""Progress of long work, wherever it runs (issue 18): a live bar on a terminal and in a
notebook (tqdm), and anywhere else (a batch job, CI, nohup, a pipe) a plain line at most every
`interval` seconds, with what is done, the quantity of the work (e.g. fem2d's step, simulated
time and apex rise) and the time left.

The plain lines go through the logger "ejecta.progress" at level INFO when the program has
configured logging for it (a handler on it or an ancestor, and INFO enabled: the `compare`
command does, and so does logging.basicConfig(level=logging.INFO)), and straight to stderr
otherwise, so that a plain Python script run in the background still says where it is. `set_quiet(True)` (the command line's -q) turns every
progress display off; a call's `progress=False` turns its own off.

Used by fem2d's dome run and compare's sweeps; radial solves take milliseconds and show none.
"""
from __future__ import annotations

import logging
import math
import os
import sys
import time

__all__ = ["Progress", "display_mode", "set_display", "set_quiet", "line", "LOG", "INTERVAL"]

LOG = logging.getLogger("ejecta.progress")
INTERVAL = 5.0                 # seconds between two plain lines
_DISPLAY = [None]              # None: automatic; "off" (-q) or "lines" (-v: beside the step lines)


def set_display(mode) -> None:
    """The process's progress display: None (automatic), "off" or "lines" (plain lines even on
    a terminal: what `compare -v` uses, so that its step lines are not glued onto a bar).
    A call's own progress= ("bar", "lines", False) still wins."""
    if mode not in (None, "off", "lines"):
        raise ValueError(f"set_display({mode!r}): it must be None, 'off' or 'lines'")
    _DISPLAY[0] = mode


def set_quiet(quiet: bool) -> None:
    """Turn every progress display of this process off (True) or back to automatic."""
    set_display("off" if quiet else None)


def _stderr():
    """sys.stderr, or None where there is none (`2>&-`, pythonw)."""
    return getattr(sys, "stderr", None)


def _in_notebook() -> bool:
    """A Jupyter kernel (ipykernel's shell), not a terminal IPython."""
    if "ipykernel" not in sys.modules:
        return False
    ip = sys.modules.get("IPython")
    try:
        shell = ip.get_ipython() if ip is not None else None
    except Exception:
        return False
    if shell is None:
        return False
    try:                                         # Colab's shell and others derive from it
        from ipykernel.zmqshell import ZMQInteractiveShell
    except ImportError:
        return False
    return isinstance(shell, ZMQInteractiveShell)


def display_mode(enabled=None, stream=None) -> str:
    """"bar" (a terminal), "notebook", "lines" (anything else) or "off". enabled: None for
    automatic, False for off, True for on (a bar or lines, as the stream allows), or one of
    the mode names to force it."""
    if enabled in ("bar", "notebook", "lines", "off"):
        return enabled
    if enabled is False or (enabled is None and _DISPLAY[0] == "off"):
        return "off"
    stream = _stderr() if stream is None else stream
    if stream is None:                           # no stderr at all: nowhere to show it
        return "off"
    if enabled is None and _DISPLAY[0] == "lines":
        return "lines"
    if _in_notebook():
        return "notebook"
    try:
        tty = stream.isatty()
    except (AttributeError, ValueError, OSError):  # a closed or unusual stream
        tty = False
    return "bar" if tty else "lines"


def line(msg: str, stream=None) -> None:
    """One progress line (a stage begun or ended) where the plain lines go: the logger when it
    is configured, stderr otherwise; nothing when quiet. A stream that fails (closed, a full
    disk, a reader gone) loses the line, never the work."""
    if _DISPLAY[0] == "off":
        return
    if stream is None and LOG.isEnabledFor(logging.INFO) and LOG.hasHandlers():
        LOG.info(msg)
        return
    try:
        stream = _stderr() if stream is None else stream
        if stream is None:
            return
        stream.write(msg + "\n")
        stream.flush()
    except (OSError, ValueError, AttributeError):
        pass


def _have_widgets() -> bool:
    import importlib.util
    return importlib.util.find_spec("ipywidgets") is not None


def _clock(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class Progress:
    """Progress of one piece of work towards `total` (any unit: variants, or the fraction of
    the dome's rise to breakdown).

        p = Progress("fem2d", total=1.0, unit="of the rise")
        p.update(0.31, "step 40, t = 12.1 ms, apex rise 4.2 cm")
        p.close("done: 94 steps")

    update() is cheap when nothing is shown: a bar refreshes at most twice a second, a plain
    line at most every `interval` seconds (the first one at the first update)."""

    def __init__(self, what: str, total: float, unit: str = "", enabled=None, interval: float = INTERVAL,
                 stream=None, percent: bool = False, initial: float = 0.0):
        self.what, self.total, self.unit, self.interval, self.percent = what, float(total), unit, interval, percent
        self.initial = float(initial)           # done before this start (a resumed sweep): not in the rate
        self.stream = stream
        self.mode = display_mode(enabled, stream)
        self.t0 = time.perf_counter()
        self.done = self.initial
        self.last = -math.inf
        self.bar = None                         # the tqdm bar, made at the first update

    def _tqdm(self):
        if self.mode == "notebook" and _have_widgets():   # (update() falls back to lines if this fails)
            from tqdm.notebook import tqdm
        else:                                   # a notebook without ipywidgets: the text bar, no warning
            from tqdm import tqdm
        fmt = ("{desc}: {percentage:5.1f}% |{bar}| [{elapsed}<{remaining}]{postfix}" if self.percent else
               "{desc}: {n_fmt}/{total_fmt} |{bar}| [{elapsed}<{remaining}, {rate_fmt}]{postfix}")
        kw = {} if self.stream is None else {"file": self.stream}
        if self.mode == "bar":                  # the size of stderr's terminal (stdout may be a file)
            stream = self.stream if self.stream is not None else _stderr()
            try:
                size = os.get_terminal_size(stream.fileno())
                cols, rows = size.columns, size.lines
            except (AttributeError, ValueError, OSError):
                cols, rows = 0, 0
            kw["ncols"], kw["nrows"] = cols or 100, rows or 24   # a bare pty gives 0 x 0
            enc = getattr(stream, "encoding", None) or ""
            kw["ascii"] = "utf" not in enc.lower()  # block characters would fail on an ASCII terminal
        whole = lambda v: int(v) if float(v).is_integer() else v          # 50/100, not 50.0/100.0
        return tqdm(total=whole(self.total), initial=whole(self.initial), desc=self.what, unit=self.unit or "it",
                    bar_format=fmt, mininterval=0.5, leave=True, **kw)

    def left(self) -> float:
        """Seconds left at the mean rate since the start (inf before any progress)."""
        el = time.perf_counter() - self.t0
        if self.done <= self.initial or el <= 0:
            return math.inf
        return el * max(self.total - self.done, 0.0) / (self.done - self.initial)

    def _amount(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        if self.percent:
            return f"{100 * self.done / self.total if self.total > 0 else 0.0:.1f}%" + unit
        el = time.perf_counter() - self.t0
        rate = (self.done - self.initial) / el if el > 0 else 0.0
        return f"{self.done:g}/{self.total:g}{unit}" + (f" ({rate:.3g}/s)" if rate > 0 else "")

    def update(self, done: float, text: str = "", force: bool = False) -> None:
        self.done = min(float(done), self.total) if self.total > 0 else float(done)
        if self.mode == "off":
            return
        if self.mode in ("bar", "notebook") and self.bar is None:
            try:
                self.bar = self._tqdm()
            except Exception:                   # a stream that cannot take it, a broken ipywidgets
                self.bar = None
            if self.bar is None:
                self.mode = "lines"
        if self.bar is not None:
            try:
                self.bar.set_postfix_str(text, refresh=False)
                step = self.done - self.bar.n
                self.bar.update(int(step) if float(step).is_integer() and not self.percent else step)
            except (OSError, ValueError):       # a terminal gone or full: the work goes on
                self.mode, self.bar = "off", None
            return
        now = time.perf_counter()
        if not force and now - self.last < self.interval:
            return
        self.last = now
        left = self.left() if self.total > 0 and self.done - self.initial >= 0.01 * self.total else math.inf
        self._line(f"{self.what}: {self._amount()}" + (f", {text}" if text else "")
                   + f"; {_clock(now - self.t0)} elapsed, "
                   + (f"about {_clock(left)} left" if math.isfinite(left) else "time left not known yet"))

    def _line(self, msg: str) -> None:
        line(msg, self.stream)

    def close(self, text: str = "") -> None:
        """The end: the bar closes (with text as its last postfix), a plain line says it."""
        mode, self.mode = self.mode, "off"      # once: a second close (an error after the end) says nothing
        if mode == "off":
            return
        if self.bar is not None:
            bar, self.bar = self.bar, None
            try:
                if text:
                    bar.set_postfix_str(text, refresh=False)
                bar.close()
            except (OSError, ValueError):
                pass
            return
        if mode == "lines":
            self._line(f"{self.what}: {text or 'done'} in {_clock(time.perf_counter() - self.t0)}")
