"""fem2d's wall time against the code of an earlier commit, for changes that leave the answers
as they were (so that no switch of today's code can stand for the old one): the commit checked
out in a temporary git worktree, then fresh processes of `fem2d.solve(scene, preset)` from that
worktree and from this checkout, alternating, one round after another. A first round warms each
side's numba cache and is not counted. Prints each run (wall time, steps, Newton iterations,
R+ to all digits) and, per scene, the median ratio now / then; says so when any answer differs.

    taskset -c 1 python benchmarks/fem2d_against_commit.py --commit 617c9dd [--scenes sand-404,schooner]
                                                         [--preset coarse] [--rounds 4] [--warm-preset coarse]
    python benchmarks/fem2d_against_commit.py --commit e1f1e8d --scenes schooner --preset fine --rounds 1 \
        --warm-preset coarse --side-by-side --stop-then-after 3

--side-by-side runs the two sides of a round at the same time, each pinned to a core of its own
(the cores swap every round), for runs too long to take one after the other; both then share the
machine's memory and caches alike, each with its thread pools held to one thread (OMP, OpenBLAS,
MKL, numba; unless set by the caller). --stop-then-after F (with --side-by-side) stops the earlier
commit's run once it has taken F times as long as today's, and reports it as a bound: "> X s"
and the ratio "< Y / X" (both the wall times of the processes, import included). That is how a
goal such as "3 x faster" is settled without waiting for a baseline that takes hours.

The worktree is made in a temporary folder and removed at the end (also on Ctrl-C and SIGTERM:
130 and 143, one line, through scripts/_study.run); nothing of this checkout is touched. A bad
--commit, --scenes, --preset or --rounds is one line and exit 2; a run that fails (an old
commit without the scene, say) is one line naming it and exit 1.
"""
import argparse
import ctypes
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
from _study import StudyInputError, run  # noqa: E402
ONE = ("import json, sys\nimport fem2d\n"
       "r = fem2d.solve(sys.argv[1], sys.argv[2], progress=False)\n"
       "print(json.dumps(dict(wall=r.wall_time, steps=r.steps, newton=int(sum(r.history['newton'])), "
       "R=repr(r.crater_radius))))\n")


def _child_setup(cpu):
    """In the child before exec: killed with this process (PR_SET_PDEATHSIG), so that no run of
    hours outlives a crash or a hang-up; pinned to `cpu` when given."""
    def setup():
        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)     # PR_SET_PDEATHSIG (Linux)
        except (OSError, AttributeError):
            pass
        if cpu is not None:
            os.sched_setaffinity(0, {cpu})
    return setup


# a pinned run's thread pools held to its one core (unless the caller set them)
ONE_THREAD = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")}


def start(where, scene, preset, live, cpu=None):
    """A fresh process of ONE in `where` (pinned to `cpu` when given), its output to temporary
    files; in `live` from the moment it exists."""
    env = {**os.environ, "PYTHONPATH": str(where)}
    if cpu is not None:
        env = {**ONE_THREAD, **env}
    out, err = tempfile.TemporaryFile("w+"), tempfile.TemporaryFile("w+")
    try:
        p = subprocess.Popen([sys.executable, "-c", ONE, scene, preset], cwd=where, env=env, stdout=out, stderr=err,
                             text=True, preexec_fn=_child_setup(cpu))
    except BaseException:
        out.close(), err.close()
        raise
    live.append(p)
    p.files, p.t0, p.what = (out, err), time.monotonic(), (scene, preset, where)
    return p


def finish(p):
    """The result of a process of start() that has ended: its JSON line, and "elapsed", its wall
    time as this process saw it (import included)."""
    elapsed = time.monotonic() - p.t0
    out, err = p.files
    out.seek(0), err.seek(0)
    stdout, stderr = out.read(), err.read()
    out.close(), err.close()
    scene, preset, where = p.what
    if p.returncode != 0:
        if p.returncode in (-2, 130):             # the child took the Ctrl-C too
            raise KeyboardInterrupt
        last = stderr.strip().splitlines()[-1] if stderr.strip() else f"exit status {p.returncode}"
        sys.exit(f"{Path(sys.argv[0]).name}: fem2d.solve({scene!r}, {preset!r}) failed in {where}: {last}")
    return dict(json.loads(stdout.strip().splitlines()[-1]), elapsed=elapsed)


def one_run(where, scene, preset, live):
    p = start(where, scene, preset, live)
    p.wait()
    live.remove(p)
    return finish(p)


def side_by_side(then, now, scene, preset, cpus, stop_after, live, said):
    """Both sides at once, "then" on cpus[0] and "now" on cpus[1], watched together: a side that
    fails is reported at once, and each side's result is passed to said(side, result, cpu) as it
    ends (a run of hours is on the screen before its partner ends); with stop_after, "then" is
    stopped once it has run stop_after times as long as "now" took, and returned as
    {"stopped": its elapsed time}."""
    pt = start(then, scene, preset, live, cpus[0])
    pn = start(now, scene, preset, live, cpus[1])
    res = {}
    while len(res) < 2:
        for side, p, cpu in (("then", pt, cpus[0]), ("now", pn, cpus[1])):
            if side not in res and p.poll() is not None:
                live.remove(p)
                res[side] = finish(p)
                said(side, res[side], cpu)
        if "now" in res and "then" not in res and stop_after is not None:
            ran = time.monotonic() - pt.t0
            if ran >= stop_after * res["now"]["elapsed"]:
                pt.kill()
                pt.wait()
                live.remove(pt)
                for f in pt.files:
                    f.close()
                res["then"] = dict(stopped=ran)
                said("then", res["then"], cpus[0])
        if len(res) < 2:
            time.sleep(0.2)
    return res["then"], res["now"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--commit", required=True)
    ap.add_argument("--scenes", default="sand-404,schooner")
    ap.add_argument("--preset", default="coarse")
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--warm-preset", default=None,
                    help="the preset of the warm-up round (default: --preset; coarse warms the cache as well in a "
                         "fraction of a medium or fine run's time)")
    ap.add_argument("--side-by-side", action="store_true",
                    help="run the two sides of a round at the same time, each on a core of its own")
    ap.add_argument("--stop-then-after", type=float, default=None, metavar="F",
                    help="with --side-by-side: stop the earlier commit's run once it has taken F times as long as "
                         "today's, and report a bound")
    a = ap.parse_args(argv)
    from fem2d.presets import PRESETS
    from radial import load_scene
    if a.rounds < 1:
        raise StudyInputError(f"--rounds = {a.rounds}: give at least 1")
    if a.stop_then_after is not None and (not a.side_by_side or not a.stop_then_after > 1.0):
        raise StudyInputError(f"--stop-then-after = {a.stop_then_after:g}: it needs --side-by-side and a factor "
                              "above 1")
    cpus = sorted(os.sched_getaffinity(0))
    if a.side_by_side and len(cpus) < 2:
        raise StudyInputError(f"--side-by-side needs two cores; this process may use {len(cpus)} "
                              "(run it without taskset)")
    for name, value in (("--preset", a.preset), ("--warm-preset", a.warm_preset)):
        if value is not None and value not in PRESETS:
            raise StudyInputError(f"{name} = {value!r}: allowed are {', '.join(PRESETS)}")
    scenes = []
    for scene in a.scenes.split(","):
        try:
            load_scene(scene)
        except ValueError as e:
            raise StudyInputError(f"--scenes: {e}") from None
        # a scene file by its path: absolute, since the runs start in the worktree and here
        scenes.append(str(Path(scene).resolve()) if Path(scene).is_file() else scene)
    rev = subprocess.run(["git", "rev-parse", "--verify", "--quiet", f"{a.commit}^{{commit}}"], cwd=ROOT,
                         capture_output=True, text=True)
    if rev.returncode != 0:
        raise StudyInputError(f"--commit = {a.commit!r}: not a commit of the repository at {ROOT}")
    try:
        tmp = tempfile.mkdtemp(prefix="fem2d-then-")
    except OSError as e:
        raise StudyInputError(f"no temporary folder can be made for the worktree ({e.strerror}: "
                              f"{tempfile.gettempdir()}); set TMPDIR to a writable folder") from None
    then = Path(tmp) / "tree"
    try:
        w = subprocess.run(["git", "worktree", "add", "--detach", str(then), rev.stdout.strip()], cwd=ROOT,
                           capture_output=True, text=True)
        if w.returncode != 0:
            sys.exit(f"{Path(sys.argv[0]).name}: git worktree add failed: {w.stderr.strip().splitlines()[-1]}")
        runs, live = {}, []
        try:
            for rnd in range(a.rounds + 1):
                for scene in scenes:
                    counted = rnd > 0
                    preset = a.preset if counted else (a.warm_preset or a.preset)

                    def said(side, r, cpu):
                        on = "" if cpu is None else f" (core {cpu})"
                        if "stopped" in r:
                            print(f"round {rnd} {scene} {preset} {side}{on}: stopped after {r['stopped']:.2f} s",
                                  flush=True)
                        else:
                            print(f"round {rnd}{'' if counted else ' (warm-up)'} {scene} {preset} {side}{on}: "
                                  f"{r['wall']:.2f} s ({r['elapsed']:.2f} s with the import), {r['steps']} steps, "
                                  f"{r['newton']} Newton, R+ {r['R']}", flush=True)
                        if counted:
                            runs.setdefault((scene, side), []).append(r)
                    if a.side_by_side:
                        c = (cpus[0], cpus[1]) if rnd % 2 == 0 else (cpus[1], cpus[0])
                        side_by_side(then, ROOT, scene, preset, c, a.stop_then_after if counted else None, live, said)
                    else:
                        for side, where in (("then", then), ("now", ROOT)):
                            said(side, one_run(where, scene, preset, live), None)
        finally:                                      # no run outlives this process
            for p in live:
                p.kill()
                p.wait()
        print("\n(the solves' own wall times; a row with a stopped run: the processes' times, import included)")
        print(f"| scene, {a.preset} | {a.commit} [s] | now [s] | median ratio | same answers |\n|---|---|---|---|---|")
        for scene in scenes:
            t, n = runs[(scene, "then")], runs[(scene, "now")]
            stopped = [x for x in t if "stopped" in x]
            if stopped:                               # a bound: the elapsed times, import included
                walls = [", ".join(f"> {x['stopped']:.2f}" if "stopped" in x else f"{x['elapsed']:.2f}" for x in t),
                         ", ".join(f"{x['elapsed']:.2f}" for x in n)]
                mt = statistics.median(x.get("stopped", x.get("elapsed")) for x in t)
                mn = statistics.median(x["elapsed"] for x in n)
                print(f"| {scene} | {walls[0]} | {walls[1]} | < {mn / mt:.3f} ({mn:.2f} / > {mt:.2f}; "
                      f"{len(stopped)} of {len(t)} stopped; wall times with the import) | "
                      f"not known: stopped runs have no answer |")
                continue
            same = all((x["steps"], x["newton"], x["R"]) == (t[0]["steps"], t[0]["newton"], t[0]["R"]) for x in t + n)
            mt, mn = statistics.median(x["wall"] for x in t), statistics.median(x["wall"] for x in n)
            walls = [", ".join(f"{x['wall']:.2f}" for x in side) for side in (t, n)]
            print(f"| {scene} | {walls[0]} | {walls[1]} | {mn / mt:.2f} ({mn:.2f} / {mt:.2f}) | "
                  f"{'yes' if same else 'NO: the paths differ'} |")
    finally:                                          # also on Ctrl-C, SIGTERM and a failed run
        if then.exists():
            subprocess.run(["git", "worktree", "remove", "--force", str(then)], cwd=ROOT, capture_output=True)
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    run(main)
