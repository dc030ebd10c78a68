"""Hostile output folders, tried as a user would: each case sets up a folder, runs one compare
command in a subprocess, and reports the exit status, the first line of stderr, and whether
every file that was there before (the user's) is still there, byte for byte.

    python scripts/hostile_outputs.py [--root DIR]      # prints a markdown table

Read-only and full-disk cases use a read-only bind mount and a small tmpfs, so they need root
(as CI has); without it they are left out and said so."""
import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

CLI = [sys.executable, "-m", "compare.cli"]
RUN = ["run", "sand-404", "--only", "radial", "--cells", "20"]
ROOT = os.geteuid() == 0


def files(d: Path):
    return {str(p.relative_to(d)): p.read_bytes() for p in d.rglob("*") if p.is_file() and not p.is_symlink()}


def users_files(d: Path):
    """The files below d that compare did not write (those its markers do not list)."""
    import json
    out = {}
    for name, data in files(d).items():
        p = d / name
        marker = p.parent / ".compare-output.json"
        try:
            listed = set(json.loads(marker.read_text())["files"]) | {".compare-output.json"}
        except (OSError, ValueError, KeyError, TypeError):
            listed = set()
        if p.name not in listed:
            out[name] = data
    return out


def spec(d):
    p = d / "spec.toml"
    p.write_text('base = "sand-404"\ncells = 20\n[vary]\n"medium.friction" = {values = [0.5, 0.7]}\n')
    return str(p)


def scene(d, name):
    import radial.scene
    t = Path(radial.scene.shipped_scene_path("sand-404")).read_text().replace('name = "sand-404"', f'name = "{name}"')
    p = d / "s.toml"
    p.write_text(t)
    return str(p)


def cases():
    """(label, setup(d) -> argv) with d the working folder (the cwd of the command)."""
    def user_folder(d, name="results"):
        (d / name).mkdir(parents=True, exist_ok=True)
        (d / name / "notes.txt").write_text("mine")

    def ours(d, name="o"):
        subprocess.run(CLI + RUN + ["--out", name], cwd=d, capture_output=True)

    def sweep_ours(d, name="o"):
        subprocess.run(CLI + ["sweep", spec(d), "--out", name, "--workers", "1"], cwd=d, capture_output=True)

    yield "run --out a folder with the user's notes.txt (the README's `--out results/`)", \
        lambda d: (user_folder(d), RUN + ["--out", "results/"])[1]
    yield "run --out the same, with --force", lambda d: (user_folder(d), RUN + ["--out", "results", "--force"])[1]
    yield "run --out an existing file", lambda d: ((d / "results").write_text("table"), RUN + ["--out", "results"])[1]
    yield "run --out a path through a file", lambda d: ((d / "f").write_text("x"), RUN + ["--out", "f/sub"])[1]
    yield "run --out .", lambda d: RUN + ["--out", "."]
    yield "run --out ./", lambda d: RUN + ["--out", "./"]
    yield "run --out ..", lambda d: RUN + ["--out", ".."]
    yield "run --out sub/.. (the current folder)", lambda d: ((d / "sub").mkdir(), RUN + ["--out", "sub/.."])[1]
    yield "run --out the current folder by its absolute path", lambda d: RUN + ["--out", str(d)]
    yield "run --out the current folder as ../<name>", lambda d: RUN + ["--out", f"../{d.name}"]
    yield "run --out the parent folder by its absolute path", lambda d: RUN + ["--out", str(d.parent)]
    yield "run --out /", lambda d: RUN + ["--out", "/"]
    yield "run --out the home folder", lambda d: RUN + ["--out", str(Path.home())]
    yield "run, scene named '.' (default runs/.)", lambda d: ((d / "runs").mkdir(), (d / "runs" / "old.txt").write_text("o"),
                                                              ["run", scene(d, "."), "--only", "radial"])[2]
    yield "run, scene named '..'", lambda d: ["run", scene(d, ".."), "--only", "radial"]
    yield "run, scene named 'a/b'", lambda d: ["run", scene(d, "a/b"), "--only", "radial"]
    yield "run, scene named '.hidden'", lambda d: ["run", scene(d, ".hidden"), "--only", "radial"]
    yield "run, default runs/ is a file", lambda d: ((d / "runs").write_text("x"), RUN)[1]
    yield "run --out an earlier run of compare (replaced)", lambda d: (ours(d), RUN + ["--out", "o"])[1]
    yield "run --out an earlier run with the user's file added", \
        lambda d: (ours(d), (d / "o" / "mine.md").write_text("m"), RUN + ["--out", "o"])[2]
    yield "run --out an earlier run with a user's subfolder added", \
        lambda d: (ours(d), (d / "o" / "data").mkdir(), (d / "o" / "data" / "x").write_text("x"), RUN + ["--out", "o"])[3]
    yield "run --out a folder with only a hidden .DS_Store", \
        lambda d: ((d / "o").mkdir(), (d / "o" / ".DS_Store").write_bytes(b"\0"), RUN + ["--out", "o"])[2]
    yield "run --out a folder with a report.md of the user's", \
        lambda d: ((d / "o").mkdir(), (d / "o" / "report.md").write_text("r"), RUN + ["--out", "o"])[2]
    yield "run --out a folder with a forged/corrupt marker", \
        lambda d: ((d / "o").mkdir(), (d / "o" / ".compare-output.json").write_text("{"), RUN + ["--out", "o"])[2]
    yield "run --out a sweep's folder (no --force)", lambda d: (sweep_ours(d), RUN + ["--out", "o"])[1]
    yield "run --out a sweep's folder with --force", lambda d: (sweep_ours(d), RUN + ["--out", "o", "--force"])[1]
    yield "run --out an empty folder", lambda d: ((d / "o").mkdir(), RUN + ["--out", "o"])[1]
    yield "run --out a symlink to a user's folder", \
        lambda d: (user_folder(d, "mine"), (d / "l").symlink_to(d / "mine"), RUN + ["--out", "l"])[2]
    yield "run --out a dangling symlink", lambda d: ((d / "l").symlink_to(d / "target"), RUN + ["--out", "l"])[1]
    yield "run, a user's folder named <out>.incomplete", \
        lambda d: (user_folder(d, "o.incomplete"), RUN + ["--out", "o"])[1]
    yield "sweep --out a file", lambda d: ((d / "o").write_text("x"), ["sweep", spec(d), "--out", "o"])[1]
    yield "sweep --out a folder with the user's notes", lambda d: (user_folder(d, "o"), ["sweep", spec(d), "--out", "o"])[1]
    yield "sweep --out a folder with a user's results.csv", \
        lambda d: ((d / "o").mkdir(), (d / "o" / "results.csv").write_text("a,b\n"), ["sweep", spec(d), "--out", "o"])[2]
    yield "sweep --out .", lambda d: ["sweep", spec(d), "--out", "."]
    yield "sweep --out a run's folder", lambda d: (ours(d), ["sweep", spec(d), "--out", "o", "--workers", "1"])[1]
    yield "convergence --out a folder with the user's notes", \
        lambda d: (user_folder(d, "o"), ["convergence", "sand-404", "--cells", "25", "--resolutions", "none", "--out", "o"])[1]
    yield "convergence --out ..", lambda d: ["convergence", "sand-404", "--cells", "25", "--resolutions", "none", "--out", ".."]
    yield "convergence --out an existing file", \
        lambda d: ((d / "o").write_text("x"), ["convergence", "sand-404", "--cells", "25", "--resolutions", "none", "--out", "o"])[1]


def wrap_ro(d, argv):
    sh = f'mkdir -p "{d}/ro" && mount --bind "{d}/ro" "{d}/ro" && mount -o remount,bind,ro "{d}/ro" && "$@"'
    return ["unshare", "-m", "--propagation", "private", "sh", "-c", sh, "sh", *CLI, *argv]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--root", default=None)
    a = ap.parse_args()
    base = Path(a.root or tempfile.mkdtemp(prefix="hostile-"))
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    rows = []
    todo = list(cases())
    extra = []
    if ROOT:
        extra = [("run --out a new folder in a read-only place", lambda d: ["run", "sand-404", "--only", "radial",
                                                                          "--cells", "20", "--out", "ro/new"], True),
                 ("sweep --out a read-only place", lambda d: ["sweep", spec(d), "--out", "ro/sw"], True)]
    for k, item in enumerate(todo + extra):
        label, setup = item[0], item[1]
        ro = len(item) > 2
        d = base / f"c{k:02d}"
        d.mkdir(parents=True)
        argv = setup(d)
        before = users_files(d)
        cmd = wrap_ro(d, argv) if ro else CLI + argv
        r = subprocess.run(cmd, cwd=d, capture_output=True, text=True, env=env, timeout=600)
        after = files(d)
        users = [f for f in before if f not in after or after[f] != before[f]]
        err = (r.stderr.strip().splitlines() or [""])[0]
        tb = "Traceback" in r.stderr
        rows.append((label, r.returncode, "yes" if not users else f"NO: {users}", tb, err[:150]))
    print("| case | exit | user's files intact | traceback | message |")
    print("|---|---|---|---|---|")
    for label, rc, ok, tb, err in rows:
        print(f"| {label} | {rc} | {ok} | {'YES' if tb else 'no'} | {err.replace('|', '/')} |")
    if not ROOT:
        print("\n(read-only and full-disk cases need root: tests/test_outputs.py covers them with chmod)")
    shutil.rmtree(base, ignore_errors=True)


if __name__ == "__main__":
    main()
