"""The `compare` command line.

    compare list
    compare run SCENE [--only radial|radial_consistent|fem2d] [--resolution coarse|medium|fine] [--cells N] [--out DIR]
    compare convergence SCENE [--cells 25,50,...] [--resolutions coarse,medium,fine] [--out DIR] [--reuse]
    compare sweep SPEC [--out DIR] [--scheduler ADDRESS] [--workers N]
    compare decompose SCENE [--resolution coarse|medium|fine] [--mesh conformal|rays] [--cells N] [--out DIR]
    compare calibrate SPEC [--out DIR] [--workers N | --scheduler ADDRESS]
    compare docs [PAGE] [--path]
    (-q quiet, -v verbose: before or after the command)

Bad input (an unknown scene, a bad value, an unknown key or option, an unreadable file) ends
with exit status 2 and one message naming the file, the key and what is allowed; no traceback.
"""
from __future__ import annotations

import argparse
import difflib
import logging
import sys
from pathlib import Path

import radial
from radial.scene import SceneError, load_scene, scene_names

from .errors import EnvironmentFailure, UsageError
from fem2d.presets import MESH_METHODS

from .names import DECOMPOSE_RESOLUTION, DEFAULT_RESOLUTION, MODELS, RADIAL_CELLS, RESOLUTIONS
from .outputs import OutputError



class _Parser(argparse.ArgumentParser):
    def error(self, message):                      # argparse would print usage and exit 2
        if message.startswith("unrecognized arguments:"):
            words = message.split(":", 1)[1].split()
            known = sorted(_option_strings(self))
            hints = []
            for w in words:
                close = difflib.get_close_matches(w.split("=")[0], known, n=1) if w.startswith("-") else []
                hints.append(f"{w!r}" + (f" (did you mean '{close[0]}'?)" if close else ""))
            message = (f"unknown option or argument {', '.join(hints)}; the options are {', '.join(known)} "
                       f"(`{self.prog} COMMAND --help` lists each command's)")
        raise UsageError(f"{self.prog}: {message}")


def _option_strings(parser):
    """Every option string of a parser and of its sub-commands."""
    out = set()
    for a in parser._actions:
        out.update(o for o in a.option_strings if o.startswith("--"))
        if isinstance(a, argparse._SubParsersAction):
            for sub in a.choices.values():
                out |= _option_strings(sub)
    return out


def _int_in(option, low, high):
    """An argparse type: an integer from low to high, or a message naming the option."""
    def f(text):
        try:
            n = int(text)
        except ValueError:
            n = None
        if n is None or not low <= n <= high:
            why = ""
            if option == "--cells":
                why = (" (the range whose answers are verified, docs/limits.md 'Resolution': below 10 cells "
                       "sand-404 comes out a camouflet or with half its crater radius; radial.solve runs others)")
            raise argparse.ArgumentTypeError(f"{option} {text!r}: it must be an integer from {low} to {high}{why}")
        return n
    return f


_cells = _int_in("--cells", *radial.VERIFIED_CELLS)      # the verified range (docs/limits.md, "Resolution")
_revolve = _int_in("--revolve", 0, 360)
_workers = _int_in("--workers", 1, 1024)
_timing = _int_in("--timing", 1, 1000)


def _choice(options):
    def f(text):
        if text in options:
            return text
        close = difflib.get_close_matches(text, options, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise argparse.ArgumentTypeError(f"{text!r}{hint}: it must be one of {', '.join(options)}")
    return f


EXIT = ("exit status: 0 done; 2 bad input (an unknown scene, key, value or option, an unreadable file, an "
        "output folder holding files compare did not write) or a failure of the environment, one line on "
        "stderr; 130 Ctrl-C, 143 SIGTERM (what was finished is kept, said on stderr); 1 an internal error")


def _epilog(outputs, docs, exit_extra=""):
    return (f"outputs: {outputs}\n\n{EXIT}{exit_extra}.\n\n"
            f"documentation: `compare docs {docs}` (docs/{docs}.md); `compare docs` lists the pages")


def _common():
    """-q / -v, accepted before and after the command."""
    c = argparse.ArgumentParser(add_help=False)
    c.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS,
                   help="only warnings and errors: no progress, no summaries")
    c.add_argument("-v", "--verbose", action="count", default=argparse.SUPPRESS,
                   help="more detail: fem2d's steps (Newton iterations, step size) on stderr")
    return c


def build_parser() -> argparse.ArgumentParser:
    common = _common()
    fmt = argparse.RawDescriptionHelpFormatter
    p = _Parser(prog="compare", parents=[common], formatter_class=fmt,
                description="Ejection explosions: the radial model of Guzhov & Korotkov (1975) and its "
                "finite-element reference, side by side.",
                epilog="Progress: a bar on a terminal, a line every few seconds elsewhere (a pipe, a batch job, "
                "CI); -q hides it.\n" + EXIT + ".\n\ndocumentation: `compare docs` (the pages of docs/, shipped "
                "with the package); `compare COMMAND --help`")
    p.add_argument("--version", action="version", version=f"%(prog)s {radial.__version__}")
    sub = p.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")
    sub.required = True
    add = lambda name, **kw: sub.add_parser(name, parents=[common], formatter_class=fmt, **kw)  # noqa: E731
    ls = add("list", help="the shipped scenes, studies and calibrations, one a line, with title and source",
             epilog="outputs: the list on stdout; `compare list scenes` prints the scenes alone (a name, title and "
             "source a line, for scripts).\n\n" + EXIT + ".")
    ls.add_argument("what", nargs="?", default="all", type=_choice(("all", "scenes", "studies", "calibrations")),
                    metavar="{all,scenes,studies,calibrations}", help="what to list (default: all)")
    models = "{" + ",".join(MODELS) + "}"
    res = "{" + ",".join(RESOLUTIONS) + "}"
    r = add("run", help="run a scene with both models (or --only one) and write the outputs",
            epilog=_epilog("into --out (default runs/<scene>/), written into a temporary folder and moved into "
                           "place when complete: metrics.json (every number), report.md (tables, figures, "
                           "provenance), the figures profiles.png, histories.png, pressure.png, craters.png, heap.png, "
                           "fem2d_breakdown.png and view3d.png (the 3D view), radial.pvd / radial_consistent.pvd / fem2d.pvd with their .vtu "
                           "frames, <model>_crater.vtu, open_in_paraview.py, scene.toml (the resolved scene). Ctrl-C "
                           "during fem2d keeps the finished frames, marked incomplete", "usage"))
    r.add_argument("scene", help="a shipped scene's name (see `compare list`) or a path to a TOML file")
    r.add_argument("--only", type=_choice(MODELS), metavar=models, help="run only this model: radial (the paper "
                   "variant), radial_consistent (the consistent variant) or fem2d (default: all three)")
    r.add_argument("--resolution", type=_choice(RESOLUTIONS), default=DEFAULT_RESOLUTION, metavar=res,
                   help=f"fem2d mesh preset (default: {DEFAULT_RESOLUTION}, 0.5%% from fine in R+; medium about 6 "
                   "min for Schooner, fine about an hour)")
    r.add_argument("--cells", type=_cells, default=200, metavar="N",
                   help=f"radial model: cells in theta, {radial.VERIFIED_CELLS[0]} to {radial.VERIFIED_CELLS[1]} "
                   "(default 200)")
    r.add_argument("--out", type=Path, default=None, metavar="DIR", help="output folder (default runs/<scene name>/)")
    r.add_argument("--force", action="store_true", help="replace an output folder of another compare command (never a folder with files compare did not write)")
    r.add_argument("--timing", type=_timing, default=1, metavar="N",
                   help="time the radial model over N plain solves (the median; 1 to 1000, default 1)")
    r.add_argument("--revolve", type=_revolve, default=0, metavar="SECTORS",
                   help="write the radial model's VTK revolved into 3D with this many sectors (0 to 360; default 0: "
                   "planar)")
    c = add("convergence", help="speed against error: the radial model at 25 to 800 cells and fem2d at "
            "its presets, against the finest fem2d run",
            epilog=_epilog("into --out (default runs/<scene>/convergence/): convergence.json, convergence.md (the "
                           "table), convergence.png, fem2d_<preset>.json (each fem2d run, for --reuse) and "
                           "fem2d_<preset>_steps.csv (a row a step)", "verification"))
    c.add_argument("scene", help="a shipped scene's name or a path to a TOML file")
    c.add_argument("--cells", type=_list_of(_cells, "--cells"), default=RADIAL_CELLS, metavar="N,N,...",
                   help=f"radial resolutions, comma-separated (default {','.join(map(str, RADIAL_CELLS))})")
    c.add_argument("--resolutions", type=_list_of(_choice(RESOLUTIONS), "--resolutions"), metavar="R,R,...",
                   default=RESOLUTIONS, help=f"fem2d presets of {res}, comma-separated, coarse to fine (default all "
                   "three; fine takes about an hour); 'none' for the radial model only")
    c.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="output folder (default runs/<scene name>/convergence/)")
    c.add_argument("--force", action="store_true", help="replace an output folder of another compare command (never a folder with files compare did not write)")
    c.add_argument("--reuse", action="store_true",
                   help="take fem2d runs kept in the output folder (fem2d_<preset>.json) instead of running them")
    w = add("sweep", help="many variants of a scene from a sweep spec (TOML), on a local process pool "
            "or a Dask cluster; results.csv, resumable",
            epilog=_epilog("into --out (default runs/sweeps/<spec name>/): results.csv (a row a variant, written "
                           "as the variants finish: a stopped sweep is taken up where it stopped), sweep.json "
                           "(the spec, provenance, the options)", "studies"))
    w.add_argument("spec", help="a sweep spec: a path, or the name of a shipped study (`compare list studies`)")
    w.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="output folder (default runs/sweeps/<spec name>/)")
    w.add_argument("--force", action="store_true", help="start afresh in an output folder of compare that holds "
                   "another sweep's results or another command's outputs (never one with files compare did not write)")
    w.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on this Dask distributed scheduler (e.g. tcp://host:8786) instead of local processes")
    w.add_argument("--workers", type=_workers, default=None, metavar="N",
                   help="local processes (default: the CPUs this process may use; 1 runs in this process)")
    d = add("decompose", help="the gap between the radial model and fem2d, split into parts: fem2d with "
            "one more of the radial model's assumptions switched on at each link of a chain",
            epilog=_epilog("into --out (default runs/<scene>-decompose/): decompose.json, decompose.md (the table), "
                           "decompose.csv (a row a link), decompose.png", "usage", "; 1 a link failed or the reference has no crater (the outputs "
                           "are written all the same and say which parts are undefined)"))
    d.add_argument("scene", help="a shipped scene's name or a path to a TOML file")
    d.add_argument("--resolution", type=_choice(RESOLUTIONS), default=DECOMPOSE_RESOLUTION, metavar=res,
                   help=f"fem2d mesh preset of every fem2d link (default: {DECOMPOSE_RESOLUTION}; seven fem2d runs)")
    d.add_argument("--mesh", type=_choice(MESH_METHODS), default="conformal", metavar="|".join(MESH_METHODS),
                   help="fem2d's mesh lines in every fem2d link: conformal (default) or rays, the straight rays "
                   "from the charge (held to the rays with the full deviator, link 1 and row a, the coarse "
                   "rays mesh lands near the conformal medium mesh's answers; the ray-shear links do not; "
                   "more of its runs fail; docs/validation.md, 'The decomposition on the rays mesh')")
    d.add_argument("--cells", type=_cells, default=200, metavar="N", help="radial model: cells in theta (default 200)")
    d.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="output folder (default runs/<scene name>-decompose/)")
    d.add_argument("--force", action="store_true", help="replace an output folder of another compare command "
                   "(never a folder with files compare did not write)")
    k = add("calibrate", help="fit scene keys of one model to the observed craters of several scenes "
            "(bounded least squares); calibration.json, calibrated/<scene>.toml, report.md; resumable",
            epilog=_epilog("into --out (default runs/calibrations/<spec name>/): calibration.json (the fit, its "
                           "intervals, provenance), calibrated/<scene>.toml (only when the fit has an answer), "
                           "report.md, calibration.png, evaluations.json (every model run, for resuming)",
                           "calibration", "; 1 no answer (no crater or a failed run at the optimum); Ctrl-C keeps "
                           "the evaluations: run again to go on"))
    k.add_argument("spec", help="a calibration spec: a path, or the name of a shipped one (`compare list "
                   "calibrations`; docs/calibration.md has the format)")
    k.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="output folder (default runs/calibrations/<spec name>/)")
    k.add_argument("--force", action="store_true", help="start afresh in an output folder of compare that holds "
                   "another calibration's or another command's outputs (never one with files compare did not write)")
    g = k.add_mutually_exclusive_group()
    g.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="evaluate on this Dask distributed scheduler instead of local processes")
    g.add_argument("--workers", type=_workers, default=None, metavar="N",
                   help="local processes (default: 1, this process, for the radial models, whose runs take "
                   "milliseconds; the CPUs this process may use for fem2d)")
    o = add("docs", help="the documentation shipped with the package: list the pages, print one, or its path",
            epilog="outputs: the page's text (or the list of pages) on stdout.\n\n" + EXIT + ".")
    o.add_argument("page", nargs="?", default=None, help="a page name (e.g. usage, theory, scene-format); "
                   "default: the list of pages")
    o.add_argument("--path", action="store_true", help="print the page's file path (or the folder's) instead")
    return p


CALIBRATION_FAILED = 1        # outputs written, but no answer: a scene without a crater at the optimum


def cmd_calibrate(args) -> int:
    """Exit status 0 when the fit has an answer (warnings aside), 1 when it has none (a scene
    without a crater, or a failed run, at the optimum): calibration.json and report.md say
    why, and no calibrated scenes are written."""
    from .calibrate import calibration_spec_path, run_calibration
    path = calibration_spec_path(args.spec)
    out = args.out if args.out is not None else Path("runs") / "calibrations" / path.stem
    doc = run_calibration(path, out, workers=args.workers, scheduler=args.scheduler, force=args.force, echo=echo)
    return 0 if doc["ok"] else CALIBRATION_FAILED


def cmd_decompose(args) -> int:
    """Exit status 0 when every part is defined and they add up; 1 when a link failed (or the
    reference has no crater): the outputs are written all the same and say which parts are
    undefined."""
    from .decompose import DECOMPOSITION_FAILED, run_decompose
    scene = load_scene(args.scene)
    out = args.out if args.out is not None else Path("runs") / f"{scene.name}-decompose"
    d = run_decompose(scene, out, resolution=args.resolution, cells=args.cells, force=args.force, echo=echo,
                      mesh=args.mesh)
    return 0 if d["summary"]["status"] == "ok" else DECOMPOSITION_FAILED


LOG = logging.getLogger("compare")        # the commands' lines (echo); -q / -v set its level


def echo(*a, **k):
    """The commands' lines, through the logger "compare": warnings and notes (a line that
    starts with "warning:" or "note:", and the "  note: ..." lines of a model's summary: the
    validity notes, a budget that failed, files kept aside) at level WARNING, so that -q keeps
    them; the rest at INFO. The command line's handler writes them on stdout; a reader that
    went away (`| head`, a closed pager, a full disk) silences it instead of stopping the run:
    the outputs are written all the same."""
    msg = k.get("sep", " ").join(str(x) for x in a)
    lines = msg.split("\n")
    notes = [ln for ln in lines if ln.lstrip().startswith(("warning:", "note:"))]
    if not notes:
        LOG.info(msg)
    elif LOG.isEnabledFor(logging.INFO):
        (LOG.warning if msg.startswith("warning:") else LOG.info)(msg)
    else:                                       # -q: the notes alone, after the line they are about
        LOG.warning("\n".join(([lines[0]] if lines[0] not in notes else []) + notes))


def _print(text):
    """What a command is for (the list, a page): on stdout whatever -q says, never stopping
    on a reader that went away."""
    out = sys.stdout
    if out is None:
        return
    try:
        out.write(text + "\n")
        out.flush()
    except (OSError, ValueError):                 # a reader gone (BrokenPipeError), a full disk
        _silence(out)


def _silence(stream):
    import os
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, stream.fileno())        # later writes and the flush at exit go nowhere
    except (OSError, ValueError, AttributeError):
        pass


class _Stream(logging.Handler):
    """A handler on sys.stdout or sys.stderr as they are at each record (a caller's redirect,
    pytest's capture), the message alone; a closed pipe sends later writes to /dev/null."""

    def __init__(self, name):
        super().__init__()
        self.stream_name = name

    def emit(self, record):
        stream = getattr(sys, self.stream_name, None)
        if stream is None:                                 # `>&-` / `2>&-`: no stream at all
            return
        try:
            stream.write(self.format(record) + "\n")
            stream.flush()
        except (OSError, ValueError):                      # a reader gone, a full disk, a closed stream
            _silence(stream)


_HANDLERS = {}


def configure_logging(verbosity=0):
    """The command line's logging: the commands' lines (logger "compare") on stdout, progress
    lines ("ejecta.progress") and fem2d's step lines ("fem2d", with -v) on stderr.
    verbosity: -1 quiet (warnings, notes and errors only, no progress), 0 normal, 1 or more
    verbose (plain progress lines beside the step lines, not a bar). Returns the previous
    state, for restore_logging()."""
    from radial import _progress
    before = {"display": _progress._DISPLAY[0], "loggers": {}}
    level = logging.WARNING if verbosity < 0 else logging.DEBUG if verbosity > 0 else logging.INFO
    for name, stream, lvl in (("compare", "stdout", level), ("ejecta.progress", "stderr", level),
                              ("fem2d", "stderr", logging.DEBUG if verbosity > 0 else logging.WARNING)):
        lg = logging.getLogger(name)
        before["loggers"][name] = (lg.level, list(lg.handlers), lg.propagate)
        h = _HANDLERS.setdefault(name, _Stream(stream))
        if h not in lg.handlers:
            lg.addHandler(h)
        lg.setLevel(lvl)
        lg.propagate = False                               # not twice where the caller logs too
    _progress.set_display("off" if verbosity < 0 else "lines" if verbosity > 0 else None)
    return before


def restore_logging(before):
    """Put back what configure_logging changed (main() called from Python: the caller's
    process keeps its own logging and progress)."""
    from radial import _progress
    _progress.set_display(before["display"])
    for name, (level, handlers, propagate) in before["loggers"].items():
        lg = logging.getLogger(name)
        lg.setLevel(level)
        lg.handlers[:] = handlers
        lg.propagate = propagate


def cmd_sweep(args) -> int:
    from .sweep import run_sweep, spec_path
    path = spec_path(args.spec)
    out = args.out if args.out is not None else Path("runs") / "sweeps" / path.stem
    run_sweep(path, out, workers=args.workers, scheduler=args.scheduler, force=args.force, echo=echo)
    return 0


def _list_of(item, option):
    def f(text):
        if text == "none":
            return ()
        out = []
        for part in text.split(","):
            try:
                out.append(item(part.strip()))
            except argparse.ArgumentTypeError:
                raise
        return tuple(out)
    return f


def cmd_convergence(args) -> int:
    from .convergence import run_convergence
    scene = load_scene(args.scene)
    order = {r: i for i, r in enumerate(RESOLUTIONS)}
    out = args.out if args.out is not None else Path("runs") / scene.name / "convergence"
    run_convergence(scene, out, cells=tuple(sorted(set(args.cells))),
                    presets=tuple(sorted(set(args.resolutions), key=order.get)), reuse=args.reuse,
                    force=args.force, echo=echo)
    return 0


def cmd_list(args) -> int:
    from .calibrate import calibration_names
    from .sweep import read_spec, spec_path, study_names
    what = args.what
    if what in ("all", "scenes"):                # the scenes first, a line each, as before studies were listed
        names = scene_names()
        width = max(16, *(len(n) for n in names))
        for name in names:
            s = load_scene(name)
            src = s.source.get("scene", "")
            _print(f"{name:{width}s} {s.title}" + (f"  [{src}]" if src else ""))
    for kind, names, cmd, how in (("studies", study_names, "compare sweep NAME", "sweep spec"),
                                  ("calibrations", calibration_names, "compare calibrate NAME", "calibration spec")):
        if what not in ("all", kind):
            continue
        if what == "all":
            _print(f"\n{kind} ({cmd}; docs/{'studies' if kind == 'studies' else 'calibration'}.md):")
        for name in names():
            title = read_spec(spec_path(name, how)).get("title", "")
            _print(("  " if what == "all" else "") + f"{name:36s} {title}")
    return 0


DOCS = "compare.docs"        # docs/ of the repository, shipped in the wheel as this package's data


def _doc_pages():
    """(the folder, {page name: file}) of the installed docs, or of docs/ beside the package in
    a source checkout (an editable install does not map compare.docs)."""
    import importlib
    try:                                   # a namespace package (no __init__.py): its folder
        root = Path(next(iter(importlib.import_module(DOCS).__path__)))
        if not root.is_dir():
            raise OSError
    except (ImportError, StopIteration, OSError, TypeError):
        root = Path(__file__).resolve().parent.parent / "docs"
        if not root.is_dir():
            return None, {}
    return root, {p.name[:-3]: p for p in sorted(root.iterdir(), key=lambda q: q.name) if p.name.endswith(".md")}


def cmd_docs(args) -> int:
    root, pages = _doc_pages()
    if not pages:
        raise UsageError("compare docs: the documentation is not installed with this copy of compare")
    if args.page is None:
        if args.path:
            _print(str(root))
            return 0
        for name, p in pages.items():
            first = next((ln.lstrip("# ").strip() for ln in p.read_text(encoding="utf-8").splitlines() if ln.strip()), "")
            _print(f"{name:16s} {first}")
        _print(f"\n`compare docs PAGE` prints one; the files: {root}")
        return 0
    name = args.page[:-3] if args.page.endswith(".md") else args.page
    if name not in pages:
        close = difflib.get_close_matches(name, list(pages), n=1)
        raise UsageError(f"compare docs {args.page!r}: no such page" + (f" (did you mean '{close[0]}'?)" if close else "")
                         + f"; the pages are {', '.join(pages)}")
    _print(str(pages[name]) if args.path else pages[name].read_text(encoding="utf-8").rstrip("\n"))
    return 0


def cmd_run(args) -> int:
    from .run import run_scene
    scene = load_scene(args.scene)
    out = args.out if args.out is not None else Path("runs") / scene.name
    run_scene(scene, out=out, only=args.only, cells=args.cells, resolution=args.resolution, revolve=args.revolve,
              force=args.force, timing=args.timing, echo=echo)
    return 0


_SIGNAL = [None]          # the signal that stopped the command (exit status 128 + its number)


def _unraisable(info):
    """Python's report of an exception it cannot raise (one in a ctypes or weakref callback),
    but for our KeyboardInterrupt: a Ctrl-C / SIGTERM that landed in llvmlite's object-cache
    callback would print an "Exception ignored ... Traceback"; the signal is recorded
    (radial._signals) and acted on at the solver's next safe point instead. Once a signal has
    asked the command to stop, every such report is a consequence of it and is left out too
    (an llvmlite object whose construction the interrupt cut short fails in its __del__:
    "AttributeError: 'PassBuilder' object has no attribute '_as_parameter_'", 1 try in 12)."""
    if info.exc_type is not None and issubclass(info.exc_type, KeyboardInterrupt):
        return
    if _SIGNAL[0] is not None:
        return
    sys.__unraisablehook__(info)


def _terminate(signum, frame):
    from radial import _signals
    _SIGNAL[0] = signum
    _signals.record(signum)            # kept where compiled code loses the exception (radial._signals)
    if _signals.held():                # inside a clean-up that must finish: raised at its end
        return
    raise KeyboardInterrupt            # SIGTERM cleans up as Ctrl-C does (no half-written output)


def _stop_status(code, program):
    """The exit status of a command stopped by a signal. As the program (argv None) the process
    ends here, its output flushed, without the interpreter's finalisation: a Ctrl-C that cut
    numba's compilation short can leave llvmlite's objects half-built, and their destructors at
    exit then abort the process ("double free or corruption", status -6 instead of 130: CI,
    2026-12-18, a second Ctrl-C 0-150 ms after the first, a cold numba cache). Every output of
    compare is written and closed by then; called from Python (argv given), the status is
    returned."""
    if not program:
        return code
    import logging
    import os
    for f in (sys.stdout, sys.stderr):
        try:
            f.flush()
        except (OSError, ValueError):
            pass
    logging.shutdown()
    os._exit(code)


class _Stopping:
    """While the command stops (its last message printed), a second Ctrl-C or SIGTERM is
    ignored. As the program (argv None) it stays ignored until the process exits, so that an
    impatient second Ctrl-C cannot turn status 130 into a death by signal; called from Python
    with an argv (a caller's process, the tests), the handlers are restored."""

    def __init__(self, restore):
        self.restore = restore

    def __enter__(self):
        import signal
        self.old = {}
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                self.old[sig] = signal.signal(sig, signal.SIG_IGN)
            except ValueError:         # not the main thread
                pass
        return self

    def __exit__(self, *exc):
        import signal
        if self.restore:
            for sig, h in self.old.items():
                signal.signal(sig, h)
        return False


def main(argv=None) -> int:
    """The command line; returns the exit status: 0 done, 2 bad input or a failure of the
    environment (one line on stderr), 130 / 143 stopped by Ctrl-C / SIGTERM, 1 an internal
    error (a bug: one line, the traceback with COMPARE_DEBUG=1)."""
    import os
    import signal
    from radial import _signals
    _SIGNAL[0] = None
    _signals.clear()
    old_int = None
    old_term = None
    old_hook = sys.unraisablehook
    sys.unraisablehook = _unraisable
    try:
        old_term = signal.signal(signal.SIGTERM, _terminate)
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:   # Ctrl-C: recorded too
            old_int = signal.signal(signal.SIGINT, _terminate)
    except ValueError:                 # not in the main thread (a caller's worker): leave it
        pass
    parser = build_parser()
    before = None
    try:
        args = parser.parse_args(argv)
        before = configure_logging(-1 if getattr(args, "quiet", False) else getattr(args, "verbose", 0) or 0)
        code = {"docs": cmd_docs, "list": cmd_list, "run": cmd_run, "convergence": cmd_convergence,
                "sweep": cmd_sweep, "decompose": cmd_decompose, "calibrate": cmd_calibrate}[args.command](args)
        if _signals.pending() is not None:     # a stop that compiled code swallowed: the work finished anyway
            raise KeyboardInterrupt
        return code
    except (UsageError, SceneError, OutputError, radial.SolverOptionError) as e:
        with _Stopping(restore=argv is not None):
            print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        with _Stopping(restore=argv is not None):
            sig = _SIGNAL[0] or signal.SIGINT
            print("interrupted" if sig == signal.SIGINT else "terminated", file=sys.stderr)
        return _stop_status(128 + int(sig), argv is None)
    except EnvironmentFailure as e:
        with _Stopping(restore=argv is not None):
            print(f"error: {e}", file=sys.stderr)
        return 2
    except MemoryError:
        with _Stopping(restore=argv is not None):
            print("error: out of memory (a smaller --cells or --resolution needs less)", file=sys.stderr)
        return 2
    except OSError as e:               # the environment: a file system, a process limit
        with _Stopping(restore=argv is not None):
            print(f"error: {getattr(e, 'filename', None) or 'compare'}: {e.strerror or e}", file=sys.stderr)
        return 2
    except Exception as e:             # a bug of compare: say so in one line
        if _signals.is_interrupt(e) and not os.environ.get("COMPARE_DEBUG"):   # Ctrl-C / SIGTERM inside numba (radial._signals)
            with _Stopping(restore=argv is not None):
                sig = _SIGNAL[0] or signal.SIGINT
                print("interrupted" if sig == signal.SIGINT else "terminated", file=sys.stderr)
            return _stop_status(128 + int(sig), argv is None)
        if os.environ.get("COMPARE_DEBUG"):
            raise
        with _Stopping(restore=argv is not None):
            print(f"internal error: {type(e).__name__}: {e} (a bug of compare; COMPARE_DEBUG=1 shows the "
                  "traceback)", file=sys.stderr)
        return 1
    finally:
        if before is not None and argv is not None:     # called from Python: the caller's set-up back
            restore_logging(before)
        _signals.clear()
        if argv is not None:
            sys.unraisablehook = old_hook
        if argv is not None:           # called from Python: the caller's handlers back
            for sig, h in ((signal.SIGINT, old_int), (signal.SIGTERM, old_term)):
                if h is not None:
                    try:
                        signal.signal(sig, h)
                    except ValueError:
                        pass


if __name__ == "__main__":
    sys.exit(main())
