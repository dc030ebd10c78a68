"""Ctrl-C and SIGTERM as users send them: real signals to real `compare` processes.

A terminal's Ctrl-C goes to the whole foreground process group, so each command runs in a
session of its own and the signal goes to its group (os.killpg), or to the main process alone
(kill, as a batch system's SIGTERM does). Each must end within about 2 s with status 130 (143
for SIGTERM), leave no process of its own running, keep what the docs say it keeps and leave
no temporary file. The pool sweep is tried several times (a hang that comes one time in two
is caught); `-m slow` tries it 20 times."""
import csv
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

CLI = [sys.executable, "-m", "compare.cli"]


def _start(args, cwd):
    return subprocess.Popen(CLI + list(args), cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True, stdin=subprocess.DEVNULL)


def _wait_for_line(p, word, limit=120):
    t0 = time.monotonic()
    for line in p.stdout:
        if word in line:
            return line
        assert time.monotonic() - t0 < limit, f"no line with {word!r}"
    raise AssertionError(f"the process ended before printing {word!r}: {p.stderr.read()}")


def _group(pgid):
    """Processes of a process group still alive (not zombies)."""
    alive = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            alive.append(int(d.name))
    return alive


def _interrupt_when(p, ready, what, settle, limit=60):
    """Ctrl-C as a terminal sends it (SIGINT to p's whole process group, p started with
    start_new_session) once ready() holds and `settle` seconds more have passed; returns p's
    (stdout, stderr). p is killed if it outlives the test."""
    try:
        deadline = time.monotonic() + limit
        while not ready() and time.monotonic() < deadline and p.poll() is None:
            time.sleep(0.1)
        assert ready(), f"{what} never happened"
        time.sleep(settle)
        os.killpg(p.pid, signal.SIGINT)
        return p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)


def _children(pid):
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                    out.append(int(d.name))
            except OSError:
                pass
    return out


def _signal_and_time(p, sig, group, twice=False):
    """Send sig (to the group or the process), twice in a row if asked (an impatient user)."""
    kids = _children(p.pid)
    t0 = time.monotonic()
    (os.killpg if group else os.kill)(p.pid, sig)
    if twice:
        time.sleep(0.03)
        try:
            (os.killpg if group else os.kill)(p.pid, sig)
        except ProcessLookupError:
            pass
    try:
        out, err = p.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        p.communicate()
        raise AssertionError("the command did not end within 30 s of the signal (a hang)")
    took = time.monotonic() - t0
    time.sleep(0.3)
    left = _group(p.pid) + [k for k in kids if Path(f"/proc/{k}").exists()
                            and (Path(f"/proc/{k}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z")]
    return took, out, err, sorted(set(left))


def _spec(tmp_path, samples=200):
    spec = tmp_path / "pool.toml"
    spec.write_text('base = "schooner"\nmodels = ["radial"]\ncells = 1000\n'
                    '[vary]\n"medium.friction" = [0.3, 0.9]\n"charge.depth" = [90.0, 130.0]\n'
                    f'[design]\nkind = "lhs"\nsamples = {samples}\nseed = 3\n')
    return spec


def _rows(table):
    try:
        return list(csv.DictReader(open(table)))
    except OSError:
        return []


def _pool_try(tmp_path, k, sig, group, wait):
    """One try; wait None: signal as soon as results.csv holds finished rows (they must stay)."""
    out = tmp_path / f"sw{k}"
    p = _start(["sweep", str(_spec(tmp_path)), "--out", str(out), "--workers", "2"], tmp_path)
    _wait_for_line(p, "to run")
    if wait is None:
        t0 = time.monotonic()
        while not _rows(out / "results.csv"):
            assert time.monotonic() - t0 < 60 and p.poll() is None, "no rows written"
            time.sleep(0.05)
        seen = len(_rows(out / "results.csv"))
    else:
        time.sleep(wait)
        seen = 0
    took, _, err, left = _signal_and_time(p, sig, group, twice=(k % 4 == 1))
    want = 130 if sig == signal.SIGINT else 143
    assert p.returncode == want and "Traceback" not in err, (p.returncode, err)
    assert took < 2.0, f"try {k}: {took:.2f} s to end"
    assert not left, f"try {k}: processes left: {left}"
    rows = list(csv.DictReader(open(out / "results.csv")))       # the finished rows are kept, whole
    assert len(rows) >= seen
    assert all(r["radial_outcome"] in ("ejection", "camouflet", "fallback") for r in rows)
    assert "kept in results.csv" in err
    assert not [q.name for q in out.iterdir() if q.name.endswith(".part")]
    return took, len(rows)


def _pool_tries(tmp_path, n):
    rng = random.Random(7)
    stats = []
    for k in range(n):
        sig = signal.SIGINT if k % 3 != 2 else signal.SIGTERM
        wait = rng.uniform(0.2, 3.2) if k < n - 1 else None
        stats.append(_pool_try(tmp_path, k, sig, group=(k % 2 == 0), wait=wait))
    return stats


def test_ctrl_c_on_a_pool_sweep_ends_it_every_time(tmp_path):
    stats = _pool_tries(tmp_path, 6)
    assert any(n > 0 for _, n in stats)                  # some tries came after finished chunks


@pytest.mark.slow
def test_ctrl_c_on_a_pool_sweep_20_times(tmp_path):
    stats = _pool_tries(tmp_path, 20)
    print("pool sweep interrupts: seconds to end", [round(t, 2) for t, _ in stats], "rows kept",
          [n for _, n in stats])


def test_a_resumed_pool_sweep_after_ctrl_c_completes_the_same_table(tmp_path):
    """Interrupted, then run again: the table is that of an uninterrupted run in one process."""
    spec = _spec(tmp_path, samples=60)
    out = tmp_path / "sw"
    p = _start(["sweep", str(spec), "--out", str(out), "--workers", "2"], tmp_path)
    _wait_for_line(p, "to run")
    time.sleep(2.5)
    _signal_and_time(p, signal.SIGINT, True)
    assert p.returncode in (0, 130)
    r = subprocess.run(CLI + ["sweep", str(spec), "--out", str(out), "--workers", "2"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    one = tmp_path / "one"
    r = subprocess.run(CLI + ["sweep", str(spec), "--out", str(one), "--workers", "1"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert (out / "results.csv").read_text() == (one / "results.csv").read_text()


def test_ctrl_c_reaches_a_long_radial_solve(tmp_path):
    """A stiff sand (mu = 1e9 Pa) at 5000 cells: over a minute in one solve, one compiled call
    before the kernel was cut into chunks. Ctrl-C ends it within 2 s, with nothing written."""
    import radial.scene
    text = Path(radial.scene.shipped_scene_path("sand-404")).read_text()
    assert "shear_modulus = 3.1e5 " in text
    scene = tmp_path / "stiff.toml"
    scene.write_text(text.replace("shear_modulus = 3.1e5 ", "shear_modulus = 1.0e9 "))
    p = _start(["run", str(scene), "--only", "radial", "--cells", "5000", "--out", "o"], tmp_path)
    time.sleep(3.0)                                       # imports done, well inside the solves
    assert p.poll() is None
    took, out, err, left = _signal_and_time(p, signal.SIGINT, True)
    print(f"radial interrupt: {took:.2f} s")
    assert p.returncode == 130 and "Traceback" not in err, err
    assert took < 2.0, took
    assert not left
    assert sorted(q.name for q in tmp_path.iterdir()) == ["stiff.toml"]    # no output folder, no temporary one


def test_sigterm_reaches_a_radial_solve_called_from_python(tmp_path):
    """radial.solve itself (no CLI): SIGTERM with a handler that raises, as a caller's would."""
    code = ("import signal, radial\n"
            "def stop(*a): raise KeyboardInterrupt\n"
            "signal.signal(signal.SIGTERM, stop)\n"
            "radial.solve('schooner', 200)\n"
            "print('ready', flush=True)\n"
            "try:\n"
            "    radial.solve('schooner', 5000); radial.solve('schooner', 5000)\n"
            "except KeyboardInterrupt:\n"
            "    print('stopped', flush=True)\n")
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         cwd=tmp_path)
    assert p.stdout.readline().strip() == "ready"
    time.sleep(0.5)
    t0 = time.monotonic()
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=30)
    assert time.monotonic() - t0 < 1.0 and out.strip() == "stopped", (out, err)


def test_ctrl_c_during_fem2d_keeps_the_frames_within_2_s(tmp_path):
    p = _start(["run", "sand-404", "--resolution", "coarse", "--out", "o"], tmp_path)
    _wait_for_line(p, "radial (consistent) model")        # the radial summaries (paper, then consistent)
    _wait_for_line(p, "wall time")                        # the last one's end: fem2d is running
    time.sleep(3.0)
    took, out, err, left = _signal_and_time(p, signal.SIGINT, True)
    assert p.returncode == 130 and "Traceback" not in err, err
    print(f"fem2d interrupt: {took:.2f} s")
    assert took < 2.5, took
    assert not left
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert m["complete"] is False and m["fem2d"]["outcome"] == "interrupted"
    assert sorted(q.name for q in tmp_path.iterdir()) == ["o"]


def test_ctrl_c_on_a_dask_sweep(tmp_path):
    """A sweep on a Dask cluster (a local one, in its own process): Ctrl-C ends compare within
    2 s with the finished rows kept; the cluster, the user's, keeps running."""
    pytest.importorskip("dask.distributed")
    code = ("from dask.distributed import LocalCluster\n"
            "import time\n"
            "c = LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None)\n"
            "print(c.scheduler_address, flush=True)\n"
            "time.sleep(300)\n")
    cl = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                          start_new_session=True, cwd=tmp_path)
    try:
        addr = cl.stdout.readline().strip()
        assert addr.startswith("tcp://"), addr
        out = tmp_path / "sw"
        p = _start(["sweep", str(_spec(tmp_path, samples=400)), "--out", str(out), "--scheduler", addr], tmp_path)
        _wait_for_line(p, "to run")
        time.sleep(3.0)
        took, _, err, left = _signal_and_time(p, signal.SIGINT, False)
        print(f"dask interrupt: {took:.2f} s")
        assert p.returncode == 130 and "Traceback" not in err, err
        assert took < 2.0, took
        assert not left
        assert "kept in results.csv" in err and (out / "results.csv").exists()
        assert cl.poll() is None                          # the user's cluster is still there
    finally:
        os.killpg(cl.pid, signal.SIGKILL)
        cl.wait()


def test_an_impatient_second_ctrl_c(tmp_path):
    """Ctrl-C twice (the second 0 to 150 ms after the first, as an impatient user presses it):
    still status 130, no traceback, no worker left. A second signal that came after the first
    had been handled once killed the process by SIGINT (status -2) in about one try in six."""
    rng = random.Random(11)
    for k in range(10):
        out = tmp_path / f"sw{k}"
        p = _start(["sweep", str(_spec(tmp_path)), "--out", str(out), "--workers", "2"], tmp_path)
        _wait_for_line(p, "to run")
        time.sleep(rng.uniform(0.2, 1.0))
        kids = _children(p.pid)
        os.killpg(p.pid, signal.SIGINT)
        time.sleep(rng.uniform(0.0, 0.15))
        try:
            os.killpg(p.pid, signal.SIGINT)
        except ProcessLookupError:
            pass
        out_, err = p.communicate(timeout=30)
        assert p.returncode == 130 and "Traceback" not in err, (k, p.returncode, err)
        time.sleep(0.3)
        assert not _group(p.pid) and not [q for q in kids if Path(f"/proc/{q}").exists()
                                          and Path(f"/proc/{q}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"]


def test_ctrl_c_while_the_workers_start(tmp_path):
    """Ctrl-C the moment the first worker exists (the parent forking, the child starting):
    once lost in the fork (exit 0, the sweep ran on) or a worker's traceback and exit 2; now
    130 every time."""
    for k in range(8):
        p = _start(["sweep", str(_spec(tmp_path)), "--out", str(tmp_path / f"sw{k}"), "--workers", "2"], tmp_path)
        t0 = time.monotonic()
        while not _children(p.pid) and p.poll() is None:
            assert time.monotonic() - t0 < 60
        os.killpg(p.pid, signal.SIGINT)
        out, err = p.communicate(timeout=30)
        assert p.returncode == 130 and "Traceback" not in err, (k, p.returncode, err)
        time.sleep(0.2)
        assert not _group(p.pid)


def test_a_worker_killed_by_the_system(tmp_path):
    """A worker killed from outside (the OOM killer's SIGKILL): exit 2, one line, the finished
    rows kept (once: 'internal error', exit 1)."""
    out = tmp_path / "sw"
    p = _start(["sweep", str(_spec(tmp_path)), "--out", str(out), "--workers", "2"], tmp_path)
    _wait_for_line(p, "to run")
    t0 = time.monotonic()
    while len(_children(p.pid)) < 2:
        assert time.monotonic() - t0 < 60
    time.sleep(0.5)
    os.kill(_children(p.pid)[0], signal.SIGKILL)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 2 and "Traceback" not in err and "worker process died" in err, (p.returncode, err)
    assert "kept in results.csv" in err
    time.sleep(0.2)
    assert not _group(p.pid)


def test_ctrl_c_while_the_program_starts(tmp_path):
    """The `compare` program itself, Ctrl-C 0.1 to 0.4 s after it starts (its modules still
    loading): 130 and one word, no traceback (once: a KeyboardInterrupt traceback, -2)."""
    import shutil
    exe = shutil.which("compare", path=os.path.dirname(sys.executable))
    assert exe, "the compare program is installed beside the interpreter"
    for k, delay in enumerate((0.1, 0.15, 0.2, 0.25, 0.3, 0.4)):
        p = subprocess.Popen([exe, "run", "sand-404", "--only", "radial", "--cells", "20", "--out", f"o{k}"],
                             cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             start_new_session=True)
        time.sleep(delay)
        os.killpg(p.pid, signal.SIGINT)
        out, err = p.communicate(timeout=60)
        assert "Traceback" not in err, (delay, err)
        assert p.returncode == 130 or (p.returncode == 0 and (tmp_path / f"o{k}" / "metrics.json").exists()), \
            (delay, p.returncode, err)


def test_a_stop_that_compiled_code_swallowed_still_stops_fem2d_at_its_next_step():
    """The signal handler records the signal (radial._signals) as well as raising: where numba's
    dispatch loses the KeyboardInterrupt (CI: a SIGTERM during the first fem2d calls, with a
    cold cache, ran to the end and exited 0), fem2d stops at the start of its next step."""
    import fem2d
    from radial import _signals
    _signals.record(15)
    try:
        with pytest.raises(fem2d.Interrupted) as e:
            fem2d.solve("sand-404", resolution="coarse", progress=False)
    finally:
        _signals.clear()
    assert e.value.result.outcome == "interrupted" and e.value.result.steps == 0


def test_numbas_system_error_from_an_interrupt_is_an_interrupt(monkeypatch):
    """A KeyboardInterrupt raised inside numba's dispatch comes out as "SystemError: ...
    returned a result with an exception set" (CI, exit 1 "internal error"): fem2d keeps the
    last finished step as for Ctrl-C, and the command line says "terminated", status 143."""
    import fem2d
    import fem2d.dome as dome
    from radial import _signals
    real = dome.DomeRun.try_step
    calls = []

    def step(self, dt):
        calls.append(1)
        if len(calls) == 5:
            try:
                raise KeyboardInterrupt
            except KeyboardInterrupt as k:
                raise SystemError("CPUDispatcher(<function _ruiz>) returned a result with an exception set") from k
        return real(self, dt)
    monkeypatch.setattr(dome.DomeRun, "try_step", step)
    with pytest.raises(fem2d.Interrupted) as e:
        fem2d.solve("sand-404", resolution="coarse", progress=False)
    assert e.value.result.steps == 4
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as k:
            raise SystemError("returned a result with an exception set") from k
    except SystemError as wrapped:
        assert _signals.is_interrupt(wrapped)
    assert not _signals.is_interrupt(SystemError("a real bug"))


def test_the_command_line_reports_numbas_interrupt_error_as_an_interrupt(monkeypatch, capsys):
    import compare.run
    from compare.cli import main

    def run_scene(*a, **k):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as e:
            raise SystemError("CPUDispatcher(<function f>) returned a result with an exception set") from e
    monkeypatch.setattr(compare.run, "run_scene", run_scene)
    assert main(["run", "sand-404", "--only", "radial"]) == 130
    err = capsys.readouterr().err
    assert err.strip() == "interrupted" and "internal error" not in err


def test_an_interrupt_in_a_callback_prints_no_traceback_other_errors_still_do():
    """Ctrl-C / SIGTERM landing in llvmlite's ctypes callback: Python would print "Exception
    ignored ... Traceback" (seen with a cold numba cache); compare's hook keeps quiet about
    KeyboardInterrupt only (the signal is recorded and acted on at the next safe point)."""
    code = ("import sys, weakref\n"
            "from compare import cli\n"
            "sys.unraisablehook = cli._unraisable\n"
            "class A: pass\n"
            "def boom(_): raise KeyboardInterrupt\n"
            "def bug(_): raise ValueError('a real bug')\n"
            "a, b = A(), A()\n"
            "ra, rb = weakref.ref(a, boom), weakref.ref(b, bug)\n"
            "del a\n"
            "print('after the interrupt', flush=True)\n"
            "del b\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.strip() == "after the interrupt"
    assert "KeyboardInterrupt" not in p.stderr and "ValueError: a real bug" in p.stderr, p.stderr


def test_any_error_after_a_recorded_stop_is_the_stop_a_real_bug_is_not():
    """numba's cache save after a KeyboardInterrupt lost in llvmlite's callback raises a
    RuntimeError with no KeyboardInterrupt in its chain (CI, 2026-12-18)."""
    from radial import _signals
    half = RuntimeError("no compiled object yet for <Library 'initial_velocity' at 0x1>")
    assert not _signals.is_interrupt(half)               # no stop recorded: an error like any other
    _signals.record(signal.SIGINT)
    try:
        assert _signals.is_interrupt(half)
    finally:
        _signals.clear()
    assert not _signals.is_interrupt(half)


def _sweep_spec(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text('base = "sand-404"\nmodels = ["radial"]\ncells = 100\n'
                    '[vary]\n"medium.friction" = {values = [0.5, 0.6, 0.7, 0.8]}\n')
    return spec


@pytest.mark.parametrize("stopped", [True, False])
def test_a_pool_sweep_whose_kernel_compile_the_stop_cut_short(monkeypatch, capsys, tmp_path, stopped):
    """The CI failure, by hand: warm_kernels (the main process compiling before the fork) ends in
    numba's RuntimeError. After a recorded Ctrl-C that is an interrupt (130, "interrupted"); with
    no stop recorded it stays an internal error (status 1)."""
    import compare.sweep
    from compare.cli import main
    from radial import _signals

    def warm(*a):
        if stopped:
            _signals.record(signal.SIGINT)
        raise RuntimeError("no compiled object yet for <Library 'initial_velocity' at 0x1>")
    monkeypatch.setattr(compare.sweep, "warm_kernels", warm)
    code = main(["sweep", str(_sweep_spec(tmp_path)), "--out", str(tmp_path / "o"), "--workers", "2"])
    err = capsys.readouterr().err
    if stopped:
        assert code == 130, err
        assert "o: interrupted; 0 of 4 variants kept" in err and err.strip().endswith("interrupted")
        assert "internal error" not in err
    else:
        assert code == 1, err
        assert "stopped by an error (RuntimeError)" in err and "internal error: RuntimeError" in err
    assert _signals.pending() is None                   # main leaves no stop behind for the caller


def test_after_a_stop_a_half_built_objects_del_prints_nothing_before_it_does():
    """An llvmlite object whose __init__ the interrupt cut short fails in __del__ ("'PassBuilder'
    object has no attribute '_as_parameter_'", 1 cold-cache try in 12): once a signal asked the
    command to stop, compare's hook leaves the report out; before any signal it is printed."""
    code = ("import sys, signal\n"
            "from compare import cli\n"
            "sys.unraisablehook = cli._unraisable\n"
            "class Half:\n"
            "    def __del__(self): self._as_parameter_\n"
            "Half()\n"
            "print('before', flush=True)\n"
            "cli._SIGNAL[0] = signal.SIGINT\n"
            "Half()\n"
            "print('after', flush=True)\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.split() == ["before", "after"]
    assert p.stderr.count("AttributeError") == 1 and p.stderr.count("Traceback") == 1, p.stderr


def test_decompose_takes_an_error_after_a_stop_as_the_stop(monkeypatch, capsys, tmp_path):
    """A link whose solver raised after a recorded Ctrl-C is not a failed link: decompose stops."""
    import compare.decompose
    from compare.cli import main
    from radial import _signals
    calls = []

    def solve(lk, *a, **k):
        calls.append(lk)
        _signals.record(signal.SIGINT)
        raise RuntimeError("no compiled object yet for <Library 'x' at 0x1>")
    monkeypatch.setattr(compare.decompose, "_solve", solve)
    code = main(["decompose", "sand-404", "--out", str(tmp_path / "d")])
    err = capsys.readouterr().err
    assert code == 130 and len(calls) == 1, err
    assert "interrupted; the finished links are kept" in err and "internal error" not in err


def test_a_signal_handled_inside_a_held_clean_up_lets_it_finish_then_stops():
    """CI, 2026-12-18: a second Ctrl-C 30 ms after the first reached the process just before
    the interrupted sweep's last save; Python ran the handler inside signals_held (the signal
    was already in) and its KeyboardInterrupt cut the save and its message short. Now the
    handler only records it there, and the block's end raises it."""
    from compare import cli
    from compare.outputs import signals_held
    from radial import _signals
    done = []
    try:
        with pytest.raises(KeyboardInterrupt):
            with signals_held():
                with signals_held():                       # nested: raised at the outermost end
                    cli._terminate(signal.SIGINT, None)    # as Python runs the handler inside the block
                    done.append("saved")
                done.append("said")
        assert done == ["saved", "said"]
        with pytest.raises(KeyboardInterrupt):             # outside a block: raised at once
            cli._terminate(signal.SIGINT, None)
        with signals_held():                               # no signal: nothing raised
            done.append("again")
    finally:
        _signals.clear()
        cli._SIGNAL[0] = None
    assert done[-1] == "again"


def test_a_stop_swallowed_in_the_kernel_compile_starts_no_worker(monkeypatch, capsys, tmp_path):
    """warm_kernels returned although a Ctrl-C came during it (numba lost the exception): the
    sweep stops before the pool, instead of running every variant first."""
    import compare.sweep
    from compare.cli import main
    from radial import _signals
    monkeypatch.setattr(compare.sweep, "warm_kernels", lambda *a: _signals.record(signal.SIGINT))
    monkeypatch.setattr(compare.sweep, "_run_pool", lambda *a, **k: pytest.fail("the pool was started"))
    code = main(["sweep", str(_sweep_spec(tmp_path)), "--out", str(tmp_path / "o"), "--workers", "2"])
    err = capsys.readouterr().err
    assert code == 130 and "o: interrupted; 0 of 4 variants kept" in err, err


def test_a_stop_during_the_commit_leaves_the_outputs_whole_and_says_so(monkeypatch, capsys, tmp_path):
    """Review, 2026-12-18: a Ctrl-C whose handler Python ran inside the commit raised at the
    held block's end, after the new outputs were in place, and the run said "its previous
    contents are unchanged". Now the commit finishes, the run says where its outputs are and
    the command ends 130."""
    import compare.outputs
    from compare import cli
    real = compare.outputs._write_marker

    def marker(*a, **k):
        cli._terminate(signal.SIGINT, None)              # as Python runs the handler inside the commit
        return real(*a, **k)
    monkeypatch.setattr(compare.outputs, "_write_marker", marker)
    out = tmp_path / "o"
    code = cli.main(["run", "sand-404", "--only", "radial", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 130, err
    assert json.loads((out / "metrics.json").read_text())["complete"] is True
    assert "unchanged" not in err and "nothing was written" not in err and err.strip().endswith("interrupted")
    assert not [q.name for q in tmp_path.iterdir() if q.name != "o"]       # no temporary folder left


def test_a_bug_after_fem2d_was_interrupted_is_reported_as_a_bug(monkeypatch, capsys, tmp_path):
    """compare run writes what fem2d computed up to a Ctrl-C; a bug in that writing is a bug
    (status 1, "internal error"), not "interrupted" (the stop was acted on: radial._signals.acted)."""
    import compare.run
    import fem2d
    from compare.cli import main
    from radial import _signals
    real = fem2d.solve

    def stopped(scene, **k):
        r = real(scene, resolution="coarse", max_steps=3, progress=False)
        _signals.record(signal.SIGINT)
        raise fem2d.Interrupted(r)

    def bug(*a, **k):
        raise TypeError("a bug in the writing")
    monkeypatch.setattr(fem2d, "solve", stopped)
    monkeypatch.setattr(compare.run, "make_metrics", bug)
    code = main(["run", "sand-404", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 1 and "internal error: TypeError: a bug in the writing" in err, err


def test_main_called_from_python_gives_the_callers_signal_handlers_back():
    from compare.cli import main

    def mine(*a):
        pass
    old_term = signal.signal(signal.SIGTERM, mine)
    try:
        assert main(["list", "scenes"]) == 0
        assert signal.getsignal(signal.SIGTERM) is mine
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGTERM, old_term)


def test_a_second_ctrl_c_in_the_clean_up_of_run_keeps_its_line(monkeypatch, capsys, tmp_path):
    """The run's "interrupted; ..." line is printed inside the held clean-up, so that a second
    Ctrl-C there (its handler run inside the block) does not cut it."""
    import compare.outputs
    import compare.run
    from compare import cli

    def compute(*a, **k):
        raise KeyboardInterrupt
    real = compare.outputs.Staged.discard

    def discard(self):
        cli._terminate(signal.SIGINT, None)
        real(self)
    monkeypatch.setattr(compare.run, "compute", compute)
    monkeypatch.setattr(compare.outputs.Staged, "discard", discard)
    code = cli.main(["run", "sand-404", "--only", "radial", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 130 and "o: interrupted; nothing was written" in err, err
