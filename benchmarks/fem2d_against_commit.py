"""fem2d's wall time against the code of an earlier commit, for changes that leave the answers
as they were (so that no switch of today's code can stand for the old one): the commit checked
out in a temporary git worktree, then fresh processes of `fem2d.solve(scene, preset)` from that
worktree and from this checkout, alternating, one round after another. A first round warms each
side's numba cache and is not counted. Prints each run (wall time, steps, Newton iterations,
R+ to all digits) and, per scene, the median ratio now / then; says so when any answer differs.

    taskset -c 1 python benchmarks/fem2d_against_commit.py --commit 617c9dd [--scenes sand-404,schooner]
                                                         [--preset coarse] [--rounds 4] [--warm-preset coarse]

The worktree is made in a temporary folder and removed at the end (also on Ctrl-C and SIGTERM:
130 and 143, one line, through scripts/_study.run); nothing of this checkout is touched. A bad
--commit, --scenes, --preset or --rounds is one line and exit 2; a run that fails (an old
commit without the scene, say) is one line naming it and exit 1.
"""
import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
from _study import StudyInputError, run  # noqa: E402
ONE = ("import json, sys\nimport fem2d\n"
       "r = fem2d.solve(sys.argv[1], sys.argv[2], progress=False)\n"
       "print(json.dumps(dict(wall=r.wall_time, steps=r.steps, newton=int(sum(r.history['newton'])), "
       "R=repr(r.crater_radius))))\n")


def one_run(where, scene, preset):
    env = {**os.environ, "PYTHONPATH": str(where)}
    r = subprocess.run([sys.executable, "-c", ONE, scene, preset], cwd=where, env=env, capture_output=True, text=True)
    if r.returncode != 0:
        if r.returncode in (-2, 130):             # the child took the Ctrl-C too
            raise KeyboardInterrupt
        last = r.stderr.strip().splitlines()[-1] if r.stderr.strip() else f"exit status {r.returncode}"
        sys.exit(f"{Path(sys.argv[0]).name}: fem2d.solve({scene!r}, {preset!r}) failed in {where}: {last}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--commit", required=True)
    ap.add_argument("--scenes", default="sand-404,schooner")
    ap.add_argument("--preset", default="coarse")
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--warm-preset", default=None,
                    help="the preset of the warm-up round (default: --preset; coarse warms the cache as well in a "
                         "fraction of a medium or fine run's time)")
    a = ap.parse_args(argv)
    from fem2d.presets import PRESETS
    from radial import load_scene
    if a.rounds < 1:
        raise StudyInputError(f"--rounds = {a.rounds}: give at least 1")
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
        runs = {}
        for rnd in range(a.rounds + 1):
            for scene in scenes:
                for side, where in (("then", then), ("now", ROOT)):
                    counted = rnd > 0
                    preset = a.preset if counted else (a.warm_preset or a.preset)
                    r = one_run(where, scene, preset)
                    print(f"round {rnd}{'' if counted else ' (warm-up)'} {scene} {preset} {side}: {r['wall']:.2f} s, "
                          f"{r['steps']} steps, {r['newton']} Newton, R+ {r['R']}", flush=True)
                    if counted:
                        runs.setdefault((scene, side), []).append(r)
        print(f"\n| scene, {a.preset} | {a.commit} [s] | now [s] | median ratio | same answers |\n|---|---|---|---|---|")
        for scene in scenes:
            t, n = runs[(scene, "then")], runs[(scene, "now")]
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
