"""benchmarks/fem2d_against_commit.py as a user meets it: a bad value is one line and exit 2 with
nothing made; a real Ctrl-C (SIGINT to its process group, as a terminal sends it) while it runs
ends with 130 and one line, the temporary git worktree and its folder gone."""
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_interrupts import _interrupt_when

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "benchmarks" / "fem2d_against_commit.py"


def _git_repo():
    return subprocess.run(["git", "rev-parse", "--git-dir"], cwd=ROOT, capture_output=True).returncode == 0


def _worktrees():
    return subprocess.run(["git", "worktree", "list"], cwd=ROOT, capture_output=True, text=True).stdout


pytestmark = pytest.mark.skipif(not _git_repo(), reason="needs the project as a git checkout")


@pytest.mark.parametrize("args, says", [
    (["--commit", "no-such-commit"], "--commit = 'no-such-commit': not a commit"),
    (["--commit", "HEAD", "--scenes", "nonsense"], "--scenes: nonsense: no shipped scene"),
    (["--commit", "HEAD", "--preset", "huge"], "--preset = 'huge': allowed are coarse, medium, fine"),
    (["--commit", "HEAD", "--rounds", "0"], "--rounds = 0: give at least 1"),
])
def test_a_bad_value_is_one_line_and_exit_2(tmp_path, args, says):
    before = _worktrees()
    r = subprocess.run([sys.executable, str(SCRIPT), *args], cwd=tmp_path, capture_output=True, text=True,
                       timeout=120, env={**os.environ, "TMPDIR": str(tmp_path)})
    assert r.returncode == 2, r.stderr
    assert says in r.stderr and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == [] and _worktrees() == before


def test_ctrl_c_ends_with_130_and_removes_the_worktree(tmp_path):
    before = _worktrees()
    p = subprocess.Popen([sys.executable, str(SCRIPT), "--commit", "HEAD", "--scenes", "sand-404", "--rounds", "1"],
                         cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env={**os.environ, "TMPDIR": str(tmp_path)}, start_new_session=True)
    seen = []

    def worktree():
        seen.append("fem2d-then-" in _worktrees())
        return bool(list(tmp_path.glob("fem2d-then-*/tree")))
    out, err = _interrupt_when(p, worktree, "the worktree", 1.5)     # 1.5 s: the first run under way
    assert seen[-1], "git does not list the worktree"
    assert p.returncode == 130, err
    assert err.strip() == "fem2d_against_commit.py: interrupted", err
    assert list(tmp_path.glob("fem2d-then-*")) == [] and _worktrees() == before


@pytest.mark.parametrize("args, says", [
    (["--stop-then-after", "3"], "--stop-then-after = 3: it needs --side-by-side and a factor above 1"),
    (["--side-by-side", "--stop-then-after", "0.5"], "--stop-then-after = 0.5: it needs --side-by-side"),
])
def test_a_bound_needs_both_sides_at_once_and_a_factor_above_1(tmp_path, args, says):
    before = _worktrees()
    r = subprocess.run([sys.executable, str(SCRIPT), "--commit", "HEAD", *args], cwd=tmp_path, capture_output=True,
                       text=True, timeout=120, env={**os.environ, "TMPDIR": str(tmp_path)})
    assert r.returncode == 2 and says in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert list(tmp_path.iterdir()) == [] and _worktrees() == before


def test_side_by_side_on_one_core_is_refused(tmp_path):
    r = subprocess.run([sys.executable, str(SCRIPT), "--commit", "HEAD", "--side-by-side"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=120, env={**os.environ, "TMPDIR": str(tmp_path)},
                       preexec_fn=lambda: os.sched_setaffinity(0, {min(os.sched_getaffinity(0))}))
    assert r.returncode == 2, r.stderr
    assert "--side-by-side needs two cores; this process may use 1" in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs two cores")
def test_a_slower_commit_is_stopped_and_reported_as_a_bound(tmp_path):
    # e1f1e8d, issue 16's baseline, takes about twice today's time on sand-404 coarse: stopped at
    # 1.2 x today's, it is a bound, and nothing of it is left behind (about 40 s)
    before = _worktrees()
    r = subprocess.run([sys.executable, str(SCRIPT), "--commit", "e1f1e8d", "--scenes", "sand-404", "--rounds", "1",
                        "--side-by-side", "--stop-then-after", "1.2"], cwd=tmp_path, capture_output=True, text=True,
                       timeout=600, env={**os.environ, "TMPDIR": str(tmp_path)})
    assert r.returncode == 0, r.stderr
    assert "round 1 sand-404 coarse then (core 1): stopped after" in r.stdout, r.stdout
    row = [line for line in r.stdout.splitlines() if line.startswith("| sand-404 |")]
    assert len(row) == 1 and "| > " in row[0] and "| < 0.8" in row[0], r.stdout
    assert list(tmp_path.glob("fem2d-then-*")) == [] and _worktrees() == before


def _solver_children():
    """The pids of the processes running the script's one-run program."""
    out = subprocess.run(["ps", "-eo", "pid=,args="], capture_output=True, text=True).stdout
    return {line.split()[0] for line in out.splitlines() if "fem2d.solve(sys.argv[1]" in line}


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs two cores")
def test_side_by_side_reports_a_failing_side_at_once_and_stops_the_other(tmp_path):
    # e1f1e8d has no sand-404-consistent scene: its side fails within a second or two, while
    # today's run of it takes about 11 s; the failure is reported then, not after today's run,
    # and today's run is stopped with it
    before, children = _worktrees(), _solver_children()
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, str(SCRIPT), "--commit", "e1f1e8d", "--scenes", "sand-404-consistent",
                        "--rounds", "1", "--side-by-side"], cwd=tmp_path, capture_output=True, text=True, timeout=120,
                       env={**os.environ, "TMPDIR": str(tmp_path)})
    took = time.monotonic() - t0
    assert r.returncode == 1, r.stderr
    assert "fem2d.solve('sand-404-consistent', 'coarse') failed in" in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert took < 8.0, took
    assert _solver_children() <= children
    assert list(tmp_path.glob("fem2d-then-*")) == [] and _worktrees() == before
