"""Progress wherever the work runs (issue 18, point 1): plain lines while the reference runs
when stderr is no terminal (a pipe, CI, a batch job), a live bar on a terminal (a real pty),
nothing with -q, fem2d's steps with -v."""
import json
import os
import subprocess
import sys
import time
import pytest

from radial._progress import Progress, display_mode, set_quiet

COMPARE = [sys.executable, "-m", "compare"]


def test_a_piped_run_prints_progress_lines_while_the_reference_runs(tmp_path):
    """`compare run sand-404 --resolution coarse` with stderr a pipe: fem2d's lines arrive
    while it runs (before metrics.json exists), at most one every few seconds, each with the
    step, the simulated time, the apex rise and the time left."""
    out = tmp_path / "r"
    p = subprocess.Popen(COMPARE + ["run", "sand-404", "--resolution", "coarse", "--out", str(out)],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    seen = []
    for text in p.stderr:
        seen.append((time.monotonic(), text.rstrip("\n"), (out / "metrics.json").exists()))
    assert p.wait(timeout=600) == 0
    progress = [(t, s, done) for t, s, done in seen if s.startswith("fem2d: ") and "% of the rise" in s]
    assert len(progress) >= 2, seen
    assert not any(done for _, _, done in progress), "a progress line came after the outputs"
    for _, s, _ in progress:
        assert "step " in s and "t = " in s and "apex rise " in s and ("left" in s or "not known yet" in s), s
    assert any("about " in s and " left" in s for _, s, _ in progress)
    gaps = [b[0] - a[0] for a, b in zip(progress, progress[1:])]
    assert min(gaps) > 2.0, gaps                      # a line every few seconds, not a flood
    assert seen[-1][1].startswith("fem2d: breakdown") or any(s.startswith("fem2d: breakdown") for _, s, _ in seen)
    assert json.loads((out / "metrics.json").read_text())["fem2d"]["outcome"] == "ejection"


def _in_pty(code=None, argv=None, stdout=None, cols=80):
    """Run python code (or argv) with its streams on a new pseudo-terminal of `cols` columns
    (stdout into the file `stdout` if given, as `> run.log` does); returns what the terminal
    showed."""
    import fcntl
    import pty
    import struct
    import termios
    pid, fd = pty.fork()
    if pid == 0:                                       # the child: a real terminal on every stream
        fcntl.ioctl(0, termios.TIOCSWINSZ, struct.pack("HHHH", 24, cols, 0, 0))
        if stdout is not None:
            out = os.open(stdout, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
            os.dup2(out, 1)
        os.execv(sys.executable, [sys.executable] + (["-c", code] if code is not None else argv))
    chunks = []
    while True:
        try:
            data = os.read(fd, 4096)
        except OSError:                                # EIO once the child has gone
            break
        if not data:
            break
        chunks.append(data)
    os.waitpid(pid, 0)
    return b"".join(chunks).decode("utf-8", "replace")


def test_on_a_terminal_a_live_bar_redrawn_in_place():
    shown = _in_pty("import time\nfrom radial._progress import Progress, display_mode\n"
                    "print(display_mode())\n"
                    "p = Progress('fem2d', total=1.0, unit='of the rise', percent=True)\n"
                    "for i in range(1, 5):\n    p.update(i / 5, f'step {i}'); time.sleep(0.55)\n"
                    "p.close('breakdown')\n")
    assert shown.splitlines()[0].strip() == "bar"
    frames = [f for f in shown.replace("\n", "\r").split("\r") if f.startswith("fem2d:")]
    assert len(frames) >= 3, shown                     # redrawn with carriage returns, not new lines
    assert any("80.0%" in f and "step 4" in f for f in frames), frames
    assert "|" in frames[-1] and "breakdown" in frames[-1]


def test_compare_run_on_an_80_column_terminal_draws_a_bar_that_fits_it(tmp_path):
    """`compare run sand-404 --resolution coarse > run.log` on an 80-column terminal: fem2d's bar
    is redrawn in place within 80 columns (the width of stderr's terminal, not stdout's file)
    and ends on its own line; with -v the step lines come as plain lines, never glued onto a
    bar."""
    log = tmp_path / "run.log"
    shown = _in_pty(argv=["-m", "compare", "run", "sand-404", "--resolution", "coarse", "--out",
                          str(tmp_path / "r")], stdout=str(log), cols=80)
    frames = [f for f in shown.replace("\n", "\r").split("\r") if f.startswith("fem2d:")]
    assert len(frames) >= 3, shown[-2000:]
    assert max(len(f) for f in frames) <= 80, max(frames, key=len)
    assert "%" in frames[-1] and "|" in frames[-1]
    assert "wrote " in log.read_text() and (tmp_path / "r" / "metrics.json").exists()
    verbose = _in_pty(argv=["-m", "compare", "-v", "run", "sand-404", "--resolution", "coarse", "--out",
                            str(tmp_path / "v")], stdout=str(tmp_path / "v.log"), cols=80)
    rows = verbose.replace("\r\n", "\n").split("\n")
    steps = [r for r in rows if "fem2d step " in r]
    assert len(steps) > 50 and all(r.startswith("fem2d step ") for r in steps), [r for r in steps
                                                                                 if not r.startswith("fem2d step")][:3]
    assert not any("% |" in r for r in verbose.replace("\r", "\n").split("\n"))   # no bar frame at all


def test_closed_or_full_streams_lose_lines_never_the_run(tmp_path):
    """`2>&-`, `>&-`, `> /dev/full`: the run finishes with its outputs, exit 0."""
    for k, redirect in enumerate(("2>&-", ">&-", ">/dev/full", "2>/dev/full")):
        out = tmp_path / f"o{k}"
        cmd = f"{sys.executable} -m compare run sand-404 --only radial --out {out} {redirect}"
        p = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, cwd=tmp_path, timeout=300)
        assert p.returncode == 0, (redirect, p.stdout, p.stderr)
        assert (out / "metrics.json").exists(), redirect
    code = ("import sys, fem2d\nsys.stderr.close()\n"
            "r = fem2d.solve('sand-404', resolution='coarse', max_steps=3, progress='lines')\nprint(r.steps)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0 and p.stdout.strip() == "3", p.stdout


def test_quiet_keeps_the_notes_and_the_lists(tmp_path):
    """-q hides the summaries, never a model's notes (here: a medium without friction, where
    the slope correction is not applied), and `compare -q list` still lists."""
    import radial.scene
    text = open(radial.scene.shipped_scene_path("sand-404"), encoding="utf-8").read()
    assert "friction = 0.78 " in text
    scene = tmp_path / "frictionless.toml"
    scene.write_text(text.replace("friction = 0.78 ", "friction = 0.0 ", 1))
    p = subprocess.run(COMPARE + ["-q", "run", str(scene), "--only", "radial", "--out", str(tmp_path / "d")],
                       capture_output=True, text=True, cwd=tmp_path, timeout=300)
    normal = subprocess.run(COMPARE + ["run", str(scene), "--only", "radial", "--out", str(tmp_path / "n")],
                            capture_output=True, text=True, cwd=tmp_path, timeout=300)
    notes = [ln.strip() for ln in normal.stdout.splitlines() if ln.strip().startswith("note:")]
    assert notes, normal.stdout                        # the scene has notes to keep
    assert p.returncode == 0 and all(n in p.stdout for n in notes), (p.stdout, notes)
    assert "R+ (intermediate" not in p.stdout
    listed = subprocess.run(COMPARE + ["-q", "list"], capture_output=True, text=True, timeout=120)
    assert listed.returncode == 0 and any(ln.startswith("schooner ") for ln in listed.stdout.splitlines())


def test_main_called_from_python_gives_the_callers_logging_back():
    import logging
    from compare.cli import main
    from radial import _progress
    lg = logging.getLogger("compare")
    before = (lg.level, list(lg.handlers), lg.propagate, _progress._DISPLAY[0])
    assert main(["-q", "list", "scenes"]) == 0
    assert (lg.level, list(lg.handlers), lg.propagate, _progress._DISPLAY[0]) == before


def test_quiet_prints_nothing_but_the_outputs_are_written(tmp_path):
    p = subprocess.run(COMPARE + ["-q", "run", "sand-404", "--only", "radial", "--out", str(tmp_path / "q")],
                       capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert p.returncode == 0 and p.stdout == "" and p.stderr == "", (p.stdout, p.stderr)
    assert (tmp_path / "q" / "metrics.json").exists()
    loud = subprocess.run(COMPARE + ["run", "sand-404", "--only", "radial", "--out", str(tmp_path / "l"), "-q"],
                          capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert loud.returncode == 0 and loud.stdout == ""      # -q after the command too
    normal = subprocess.run(COMPARE + ["run", "sand-404", "--only", "radial", "--out", str(tmp_path / "n")],
                            capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert "R+" in normal.stdout and "wrote " in normal.stdout


def test_verbose_gives_fem2d_a_line_a_step(capsys):
    import fem2d
    from compare.cli import configure_logging
    configure_logging(1)
    try:
        r = fem2d.solve("sand-404", resolution="coarse", max_steps=4, progress=False)
    finally:
        configure_logging(0)
    err = capsys.readouterr().err
    steps = [ln for ln in err.splitlines() if ln.startswith("fem2d step ")]
    assert len(steps) == r.steps >= 3, err
    assert "Newton iterations" in steps[0] and "dt = " in steps[0]
    fem2d.solve("sand-404", resolution="coarse", max_steps=2, progress=False)
    assert "fem2d step" not in capsys.readouterr().err        # not without -v


def test_plain_lines_at_most_every_interval_and_quiet_turns_them_off():
    import io
    buf = io.StringIO()
    p = Progress("sweep s", total=10, unit="variants", stream=buf, interval=3600.0)
    assert p.mode == "lines"                                # a StringIO is no terminal
    for k in range(1, 11):
        p.update(k)
    p.close()
    lines = buf.getvalue().splitlines()
    assert len(lines) == 2 and lines[0].startswith("sweep s: 1/10 variants") and " done in " in lines[1], lines
    set_quiet(True)
    try:
        assert display_mode(None, buf) == "off" and display_mode(False, buf) == "off"
        assert Progress("x", total=1, stream=io.StringIO()).mode == "off"
    finally:
        set_quiet(False)
    assert display_mode(None, buf) == "lines"


def test_a_library_call_with_logging_configured_logs_the_lines(caplog):
    import logging
    with caplog.at_level(logging.INFO, logger="ejecta.progress"):
        p = Progress("fem2d", total=1.0, percent=True, interval=0.0)
        mode = p.mode
        if mode == "lines":
            p.update(0.5, "step 3")
            p.close("breakdown")
    if mode != "lines":
        pytest.skip("stderr is a terminal here: the bar is shown instead")
    msgs = [r.getMessage() for r in caplog.records if r.name == "ejecta.progress"]
    assert msgs[0].startswith("fem2d: 50.0%") and "step 3" in msgs[0] and msgs[-1].startswith("fem2d: breakdown")


def test_importing_compare_does_not_touch_the_progress_or_logging_setup():
    code = ("import logging, compare, compare.cli, compare.run, compare.figures, fem2d\n"
            "print(logging.getLogger('compare').handlers, logging.getLogger().handlers)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120).stdout
    assert out.strip() == "[] []"
