"""The output policy (compare/outputs.py, docs/usage.md "Output folders") as users meet it:
real folders with their own files in them, real files in the way, real read-only places
(a read-only bind mount when the tests run as root, who ignores permission bits; chmod
otherwise), a real full disk (a small tmpfs as root; a file-size limit otherwise), symbolic
links. In every case compare either writes its outputs or exits with status 2 and one line,
and never deletes, moves or hides a file that it did not write."""
import contextlib
import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from compare.cli import main
from compare.outputs import MARKER

ROOT = os.geteuid() == 0


def snapshot(folder: Path):
    """Every file below folder (hidden ones too) with its bytes: what must survive."""
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None)
            for p in sorted(folder.rglob("*"))} if folder.exists() else None


def run(*args, capsys=None):
    code = main(list(args))
    err = capsys.readouterr().err if capsys else ""
    return code, err


def radial_run(out, *extra, capsys=None):
    return run("run", "sand-404", "--only", "radial", "--cells", "20", "--out", str(out), *extra, capsys=capsys)


def one_line_error(err):
    return err.count("\n") == 1 and err.startswith("error: ") and "Traceback" not in err


def no_temporaries(folder: Path):
    return not [p.name for p in folder.iterdir() if ".part" in p.name or ".old-" in p.name]


@contextlib.contextmanager
def read_only(folder: Path):
    """folder made read-only for real: a read-only bind mount as root, chmod a-w otherwise."""
    folder.mkdir(parents=True, exist_ok=True)
    if ROOT:
        r = subprocess.run(["mount", "--bind", str(folder), str(folder)], capture_output=True)
        if r.returncode != 0:
            pytest.skip(f"root cannot bind-mount here ({r.stderr.decode().strip()}): no read-only folder for root")
        subprocess.run(["mount", "-o", "remount,bind,ro", str(folder), str(folder)], check=True)
        try:
            yield folder
        finally:
            subprocess.run(["umount", str(folder)], check=True)
    else:
        os.chmod(folder, 0o555)
        try:
            yield folder
        finally:
            os.chmod(folder, 0o755)


# -- run: folders that are not compare's ---------------------------------------------------

def test_a_folder_with_a_users_file_is_refused(tmp_path, monkeypatch, capsys):
    """The README's own `--out results/` on a folder holding notes: refused, notes kept."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "notes.txt").write_text("mine")
    before = snapshot(tmp_path)
    code, err = radial_run("results/", capsys=capsys)
    assert code == 2 and one_line_error(err) and "notes.txt" in err and "did not write" in err, err
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("what", ["hidden file", "subfolder", "report.md alone", "corrupt marker",
                                  "metrics.json of someone else"])
def test_folders_that_only_look_like_ours_are_refused(tmp_path, monkeypatch, capsys, what):
    monkeypatch.chdir(tmp_path)
    o = tmp_path / "o"
    o.mkdir()
    if what == "hidden file":
        (o / ".DS_Store").write_bytes(b"\0\1")
    elif what == "subfolder":
        (o / "data").mkdir()
        (o / "data" / "x.csv").write_text("1,2\n")
    elif what == "report.md alone":
        (o / "report.md").write_text("my report")
    elif what == "corrupt marker":
        (o / MARKER).write_text("{not json")
        (o / "metrics.json").write_text("{}")
    else:
        (o / "metrics.json").write_text('{"accuracy": 0.9}')
    before = snapshot(tmp_path)
    for force in ((), ("--force",)):
        code, err = radial_run(o, *force, capsys=capsys)
        assert code == 2 and one_line_error(err), (what, force, err)
        assert snapshot(tmp_path) == before, (what, force)


@pytest.mark.parametrize("out", [".", "./", "..", "../", "sub/..", "ABS_CWD", "../HERE", "ABS_PARENT", "/"])
def test_the_current_folder_and_above_are_refused(tmp_path, monkeypatch, capsys, out):
    here = tmp_path / "work"
    here.mkdir()
    (here / "sub").mkdir()
    (here / "thesis.tex").write_text("chapter 1")
    monkeypatch.chdir(here)
    out = {"ABS_CWD": str(here), "../HERE": "../work", "ABS_PARENT": str(tmp_path)}.get(out, out)
    before = snapshot(tmp_path)
    code, err = radial_run(out, capsys=capsys)
    assert code == 2 and one_line_error(err), (out, err)
    assert snapshot(tmp_path) == before


def test_an_existing_file_is_never_replaced(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "results").write_text("my results table")
    before = snapshot(tmp_path)
    code, err = radial_run("results", capsys=capsys)
    assert code == 2 and one_line_error(err) and "is a file" in err
    assert snapshot(tmp_path) == before                        # nothing hidden away beside it
    code, err = radial_run("results/sub", capsys=capsys)          # a path through a file
    assert code == 2 and one_line_error(err)
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("name", [".", "..", "a/b", ".hidden", "-rf", "two words", "x" * 101])
def test_scene_names_that_are_not_plain_file_names(tmp_path, monkeypatch, capsys, name):
    """The default output folder is runs/<name>: a name '.' once replaced the whole runs/."""
    import radial.scene
    monkeypatch.chdir(tmp_path)
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "keep.txt").write_text("old study")
    text = Path(radial.scene.shipped_scene_path("sand-404")).read_text()
    scene = tmp_path / "s.toml"
    scene.write_text(text.replace('name = "sand-404"', f'name = {json.dumps(name)}', 1))
    before = snapshot(tmp_path)
    code, err = run("run", str(scene), "--only", "radial", "--cells", "20", capsys=capsys)
    assert code == 2 and one_line_error(err) and "key 'name'" in err and "plain file name" in err, err
    assert snapshot(tmp_path) == before


def test_default_folder_when_runs_is_a_file(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "runs").write_text("not a folder")
    before = snapshot(tmp_path)
    code, err = run("run", "sand-404", "--only", "radial", "--cells", "20", capsys=capsys)
    assert code == 2 and one_line_error(err) and "runs" in err
    assert snapshot(tmp_path) == before


# -- run: folders that are compare's -------------------------------------------------------

def test_an_empty_folder_and_an_earlier_run_are_used(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "o").mkdir()
    assert radial_run("o", capsys=capsys)[0] == 0
    marker = json.loads((tmp_path / "o" / MARKER).read_text())
    assert marker["command"] == "run" and "metrics.json" in marker["files"]
    assert set(marker["files"]) == {p.name for p in (tmp_path / "o").iterdir()} - {MARKER}
    first = (tmp_path / "o" / "metrics.json").read_text()
    code, err = run("run", "sand-404", "--only", "radial", "--cells", "40", "--out", "o", capsys=capsys)
    assert code == 0 and (tmp_path / "o" / "metrics.json").read_text() != first
    assert no_temporaries(tmp_path) and sorted(p.name for p in tmp_path.iterdir()) == ["o"]


def test_a_users_file_added_to_an_earlier_run_is_kept(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert radial_run("o", capsys=capsys)[0] == 0
    (tmp_path / "o" / "my-notes.md").write_text("the dome looks odd at H/3")
    before = snapshot(tmp_path)
    for force in ((), ("--force",)):
        code, err = radial_run("o", *force, capsys=capsys)
        assert code == 2 and one_line_error(err) and "my-notes.md" in err
        assert snapshot(tmp_path) == before


def test_an_output_of_an_earlier_version_without_the_marker_is_recognised(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert radial_run("o", capsys=capsys)[0] == 0
    (tmp_path / "o" / MARKER).unlink()                          # as the versions before the marker wrote it
    assert radial_run("o", capsys=capsys)[0] == 0
    assert (tmp_path / "o" / MARKER).exists()


def test_another_commands_folder_needs_force(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    spec = tmp_path / "s.toml"
    spec.write_text('base = "sand-404"\ncells = 20\n[vary]\n"medium.friction" = {values = [0.5, 0.7]}\n')
    assert run("sweep", str(spec), "--out", "o", "--workers", "1", capsys=capsys)[0] == 0
    before = snapshot(tmp_path)
    code, err = radial_run("o", capsys=capsys)
    assert code == 2 and one_line_error(err) and "compare sweep" in err and "--force" in err
    assert snapshot(tmp_path) == before
    assert radial_run("o", "--force", capsys=capsys)[0] == 0
    assert (tmp_path / "o" / "metrics.json").exists() and not (tmp_path / "o" / "results.csv").exists()
    # and the other way round: a sweep into a run's folder
    code, err = run("sweep", str(spec), "--out", "o", "--workers", "1", capsys=capsys)
    assert code == 2 and one_line_error(err) and "compare run" in err
    assert run("sweep", str(spec), "--out", "o", "--workers", "1", "--force", capsys=capsys)[0] == 0
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == [MARKER, "results.csv", "sweep.json"]


def test_a_symbolic_link_is_followed_and_kept(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "disk").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "disk" / "o")        # dangling: the folder is made there
    assert radial_run("link", capsys=capsys)[0] == 0
    assert (tmp_path / "link").is_symlink() and (tmp_path / "disk" / "o" / "metrics.json").exists()
    assert radial_run("link", capsys=capsys)[0] == 0             # the folder it points to is replaced
    assert (tmp_path / "link").is_symlink()
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "a.txt").write_text("a")
    (tmp_path / "link2").symlink_to(tmp_path / "mine")
    before = snapshot(tmp_path / "mine")
    code, err = radial_run("link2", capsys=capsys)
    assert code == 2 and one_line_error(err) and snapshot(tmp_path / "mine") == before
    assert (tmp_path / "link2").is_symlink()


def test_a_users_folder_named_like_the_incomplete_sibling(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "o.incomplete").mkdir()
    (tmp_path / "o.incomplete" / "x.txt").write_text("x")
    before = snapshot(tmp_path)
    code, err = radial_run("o", capsys=capsys)
    assert code == 2 and one_line_error(err) and "o.incomplete" in err
    assert snapshot(tmp_path) == before


# -- run: the environment fails ------------------------------------------------------------

def test_read_only_places(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    ro = tmp_path / "ro"
    ro.mkdir()
    assert radial_run(ro / "old", capsys=capsys)[0] == 0        # an earlier run, then the place turns read-only
    before = snapshot(tmp_path)
    with read_only(ro):
        for out in (ro / "new", ro / "old", ro / "deeper" / "new"):
            code, err = radial_run(out, capsys=capsys)
            assert code == 2 and one_line_error(err), (out, err)
            assert "read-only" in err or "permission denied" in err, err
            assert snapshot(tmp_path) == before
        spec = tmp_path / "s.toml"
        spec.write_text('base = "sand-404"\ncells = 20\n[vary]\n"medium.friction" = {values = [0.5, 0.7]}\n')
        code, err = run("sweep", str(spec), "--out", str(ro / "sw"), "--workers", "1", capsys=capsys)
        assert code == 2 and one_line_error(err), err
        code, err = run("convergence", "sand-404", "--cells", "25", "--resolutions", "none", "--out",
                        str(ro / "cv"), capsys=capsys)
        assert code == 2 and one_line_error(err), err
    spec.unlink()
    assert snapshot(tmp_path) == before


def test_a_full_disk(tmp_path):
    """Outputs that do not fit: exit 2, one line, nothing half-written, the earlier outputs
    whole. As root the disk is real: a 500 KiB tmpfs in a private mount namespace, where one
    run (~340 KiB) fits and replacing it (the new beside the old) does not; its listing is
    printed after the runs. Otherwise a file-size limit (EFBIG) stands in for the full disk."""
    argv = [sys.executable, "-m", "compare.cli", "run", "sand-404", "--only", "radial", "--cells", "20",
            "--out", "o"]
    disk = tmp_path / "disk"
    disk.mkdir()
    if ROOT:
        if subprocess.run(["unshare", "-m", "true"], capture_output=True).returncode != 0:
            pytest.skip("root cannot make a private mount namespace here")
        env = dict(os.environ, PYTHONPATH=str(Path(__file__).parents[1]))
        sh = (f'mount -t tmpfs -o size=500k tmpfs "{disk}" && cd "{disk}" && "$@" > /dev/null 2>&1 && '
              f'md5sum "{disk}/o/metrics.json" > /tmp/.m && '
              f'"$@" > /dev/null 2> "{tmp_path}/err"; rc=$?; cd /; md5sum -c --quiet /tmp/.m 2>&1 '
              f'| sed "s|^|CHANGED |"; rm -f /tmp/.m; ls -aR "{disk}"; exit $rc')
        r = subprocess.run(["unshare", "-m", "--propagation", "private", "sh", "-c", sh.replace("/tmp/.m", f"{tmp_path}/m"),
                            "sh", *argv], capture_output=True, text=True, env=env, timeout=300)
        err, listing = (tmp_path / "err").read_text(), r.stdout
        assert "CHANGED" not in listing and "metrics.json" in listing, listing     # the earlier run, whole
    else:
        import resource
        import signal

        def limit():
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (100_000, 100_000))
        r = subprocess.run(argv, capture_output=True, text=True, preexec_fn=limit, cwd=disk, timeout=300)
        err, listing = r.stderr, "\n".join(str(p) for p in disk.rglob("*"))
        assert "metrics.json" not in listing, listing
    assert r.returncode == 2, (r.returncode, err, listing)
    assert one_line_error(err) and ("no space left" in err or "file size limit" in err), err
    assert ".part" not in listing and ".old-" not in listing, listing


def test_output_modes_follow_the_umask(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for mask, fmode, dmode in ((0o022, 0o644, 0o755), (0o002, 0o664, 0o775)):
        old = os.umask(mask)
        try:
            out = tmp_path / f"o{mask:o}"
            assert radial_run(out, capsys=capsys)[0] == 0
            spec = tmp_path / "s.toml"
            spec.write_text('base = "sand-404"\ncells = 20\n[vary]\n"medium.friction" = {values = [0.5]}\n')
            assert run("sweep", str(spec), "--out", str(out) + "sw", "--workers", "1", capsys=capsys)[0] == 0
        finally:
            os.umask(old)
        assert stat.S_IMODE(out.stat().st_mode) == dmode
        for p in list(out.iterdir()) + list(Path(str(out) + "sw").iterdir()):
            assert stat.S_IMODE(p.stat().st_mode) == fmode, (p.name, oct(p.stat().st_mode))


# -- convergence and sweep ---------------------------------------------------------------

def test_convergence_refuses_a_users_folder_and_keeps_its_own(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "cv").mkdir()
    (tmp_path / "cv" / "data.csv").write_text("1\n")
    before = snapshot(tmp_path)
    code, err = run("convergence", "sand-404", "--cells", "25", "--resolutions", "none", "--out", "cv",
                    capsys=capsys)
    assert code == 2 and one_line_error(err) and "data.csv" in err
    assert snapshot(tmp_path) == before
    for out in (".", ".."):
        code, err = run("convergence", "sand-404", "--cells", "25", "--resolutions", "none", "--out", out,
                        capsys=capsys)
        assert code == 2 and one_line_error(err)
    assert snapshot(tmp_path) == before
    assert run("convergence", "sand-404", "--cells", "25,50", "--resolutions", "none", "--out", "cv2",
               capsys=capsys)[0] == 0
    assert run("convergence", "sand-404", "--cells", "25,50", "--resolutions", "none", "--out", "cv2",
               capsys=capsys)[0] == 0                                # its own folder again


def test_convergence_on_a_camouflet(tmp_path, monkeypatch, capsys):
    """R+ = 0 at every resolution (once a ZeroDivisionError): the table says so."""
    import radial.scene
    monkeypatch.chdir(tmp_path)
    text = Path(radial.scene.shipped_scene_path("sand-404")).read_text()
    scene = tmp_path / "deep.toml"
    scene.write_text(text.replace("depth = 0.078 ", "depth = 0.234 ", 1))
    code, err = run("convergence", str(scene), "--cells", "25,50,100", "--resolutions", "none", "--out", "cv",
                    capsys=capsys)
    assert code == 0, err
    md = (tmp_path / "cv" / "convergence.md").read_text()
    assert "camouflet" in md and "R+ 0 -> 0 -> 0 m" in md


def test_convergence_without_matplotlib(tmp_path):
    """A plain install without matplotlib: the table and the JSON, no figure, and it says so
    (once a ModuleNotFoundError after the computation)."""
    block = tmp_path / "block" / "matplotlib"
    block.mkdir(parents=True)
    (block / "__init__.py").write_text("raise ImportError('matplotlib is blocked for this test')\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path / "block"), str(Path(__file__).parents[1])]))
    r = subprocess.run([sys.executable, "-m", "compare.cli", "convergence", "sand-404", "--cells", "25,50",
                        "--resolutions", "none", "--out", "cv"], cwd=tmp_path, env=env, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "matplotlib is not installed" in r.stdout
    assert sorted(p.name for p in (tmp_path / "cv").iterdir()) == [MARKER, "convergence.json", "convergence.md"]


def _sweep_spec(tmp_path, n=6):
    spec = tmp_path / "s.toml"
    spec.write_text('base = "sand-404"\ncells = 20\n[vary]\n"medium.friction" = [0.4, 0.9]\n'
                    f'[design]\nkind = "lhs"\nsamples = {n}\nseed = 2\n')
    return spec


def test_a_truncated_results_table_is_redone(tmp_path, monkeypatch, capsys):
    """The last row cut off (a killed process, a full disk) and a row garbled: both are run
    again, and the message names their lines; the table ends as a clean run's."""
    monkeypatch.chdir(tmp_path)
    spec = _sweep_spec(tmp_path)
    assert run("sweep", str(spec), "--out", "clean", "--workers", "1", capsys=capsys)[0] == 0
    clean = (tmp_path / "clean" / "results.csv").read_text()
    assert run("sweep", str(spec), "--out", "o", "--workers", "1", capsys=capsys)[0] == 0
    lines = clean.splitlines(keepends=True)
    lines[3] = lines[3].replace("ejection", "ejec#tion")
    (tmp_path / "o" / "results.csv").write_text("".join(lines)[:-25])        # the last row truncated
    main(["sweep", str(spec), "--out", "o", "--workers", "1"])
    out = capsys.readouterr().out
    assert "2 row(s) could not be taken up" in out and "lines 4, 7" in out, out
    assert (tmp_path / "o" / "results.csv").read_text() == clean


def test_a_results_table_of_someone_else(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    spec = _sweep_spec(tmp_path)
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / "results.csv").write_text("a,b\n1,2\n")              # no sweep.json: not ours
    before = snapshot(tmp_path)
    for force in ((), ("--force",)):
        code, err = run("sweep", str(spec), "--out", "o", "--workers", "1", *force, capsys=capsys)
        assert code == 2 and one_line_error(err) and "results.csv" in err
        assert snapshot(tmp_path) == before
    # ours, but with other columns (a hand-edited table): refused, then --force starts afresh
    assert run("sweep", str(spec), "--out", "p", "--workers", "1", capsys=capsys)[0] == 0
    t = tmp_path / "p" / "results.csv"
    t.write_text(t.read_text().replace("variant,", "run,", 1))
    code, err = run("sweep", str(spec), "--out", "p", "--workers", "1", capsys=capsys)
    assert code == 2 and one_line_error(err) and "columns" in err
    assert run("sweep", str(spec), "--out", "p", "--workers", "1", "--force", capsys=capsys)[0] == 0
    assert t.read_text().startswith("variant,")


def test_a_sweep_of_another_spec_needs_force(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert run("sweep", str(_sweep_spec(tmp_path, 4)), "--out", "o", "--workers", "1", capsys=capsys)[0] == 0
    spec = _sweep_spec(tmp_path, 5)
    code, err = run("sweep", str(spec), "--out", "o", "--workers", "1", capsys=capsys)
    assert code == 2 and one_line_error(err) and "another sweep" in err
    assert run("sweep", str(spec), "--out", "o", "--workers", "1", "--force", capsys=capsys)[0] == 0
    assert len((tmp_path / "o" / "results.csv").read_text().splitlines()) == 6


def test_sweep_out_on_a_file(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "o").write_text("x")
    before = snapshot(tmp_path)
    code, err = run("sweep", str(_sweep_spec(tmp_path)), "--out", "o", "--workers", "1", capsys=capsys)
    assert code == 2 and one_line_error(err) and "is a file" in err
    assert {k: v for k, v in snapshot(tmp_path).items() if k != "s.toml"} == \
        {k: v for k, v in before.items() if k != "s.toml"}


# -- scenes ------------------------------------------------------------------------------

@pytest.mark.parametrize("title", ["two\nlines", 'a "quoted" word', "back\\slash", "tab\there", "\u00e9t\u00e9 \u2014 \u0448\u0443\u043d\u0435\u0440",
                                   "ctrl \x01 char", "'''triple'''"])
def test_scene_toml_parses_back_to_the_same_scene(tmp_path, monkeypatch, capsys, title):
    import tomllib
    import radial
    from radial.scene import scene_from_dict
    s = radial.load_scene("schooner").replace(title=title)
    s.source["scene"] = title + " (source)"
    back = scene_from_dict(tomllib.loads(s.to_toml()), "back")
    assert back.values == s.values and back.source == s.source
    # through the command line: the written scene.toml loads as a scene of its own
    p = tmp_path / "t.toml"
    p.write_text(s.to_toml(), encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    assert run("run", str(p), "--only", "radial", "--cells", "20", "--out", "o", capsys=capsys)[0] == 0
    assert radial.load_scene(str(tmp_path / "o" / "scene.toml")).values == s.values


def test_a_huge_integer_in_a_scene(tmp_path, capsys):
    import radial.scene
    text = Path(radial.scene.shipped_scene_path("sand-404")).read_text()
    p = tmp_path / "big.toml"
    p.write_text(text.replace("depth = 0.078 ", "depth = " + "9" * 400 + " ", 1))
    code, err = run("run", str(p), "--only", "radial", capsys=capsys)
    assert code == 2 and one_line_error(err) and "charge.depth" in err and "400 digits" in err
    assert len(err) < 400


def test_numba_cache_falls_back_where_nothing_is_writable(tmp_path):
    """A read-only package folder and a read-only home (a read-only container): import radial
    works, with one warning naming the temporary folder (once 'cannot cache function')."""
    import radial
    pkg = Path(radial.__file__).parent
    home = tmp_path / "home"
    home.mkdir()
    code = ("import warnings, radial\n"
            "print(radial.solve('sand-404', 20).outcome)\n")
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    env["HOME"] = str(home)
    env["TMPDIR"] = str(tmp_path / "tmp")
    (tmp_path / "tmp").mkdir()
    env["PYTHONPATH"] = str(pkg.parent)
    if ROOT:
        if subprocess.run(["unshare", "-m", "true"], capture_output=True).returncode != 0:
            pytest.skip("root cannot make a private mount namespace here")
        sh = (f'mount --bind "{pkg}" "{pkg}" && mount -o remount,bind,ro "{pkg}" && '
              f'mount --bind "{home}" "{home}" && mount -o remount,bind,ro "{home}" && exec "$@"')
        cmd = ["unshare", "-m", "--propagation", "private", "sh", "-c", sh, "sh", sys.executable, "-c", code]
    else:
        import shutil
        ro = tmp_path / "ro"
        shutil.copytree(pkg, ro / "radial", ignore=shutil.ignore_patterns("__pycache__"))
        env["PYTHONPATH"] = str(ro)
        for p in [ro, *ro.rglob("*")]:
            os.chmod(p, 0o555 if p.is_dir() else 0o444)
        os.chmod(home, 0o555)
        cmd = [sys.executable, "-c", code]
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert r.returncode == 0 and r.stdout.strip() == "ejection", r.stderr
    warnings = [ln for ln in r.stderr.splitlines() if "RuntimeWarning" in ln]
    assert len(warnings) == 1 and "ejecta-numba-" in warnings[0] and str(tmp_path / "tmp") in warnings[0], r.stderr


# -- found by the review of this policy ----------------------------------------------------

def test_files_that_only_have_the_names_of_convergence_outputs(tmp_path, monkeypatch, capsys):
    """A user's convergence.md or fem2d_mydata.json is not an old convergence output: its
    records are checked, not its name (once: overwritten, and deleted by run --force)."""
    monkeypatch.chdir(tmp_path)
    for name, text in (("convergence.md", "my notes"), ("fem2d_mydata.json", "{}")):
        d = tmp_path / name.split(".")[0]
        d.mkdir()
        (d / name).write_text(text)
        before = snapshot(tmp_path)
        code, err = run("convergence", "sand-404", "--cells", "25", "--resolutions", "none", "--out", str(d),
                        capsys=capsys)
        assert code == 2 and one_line_error(err) and name in err, err
        code, err = radial_run(d, "--force", capsys=capsys)
        assert code == 2 and one_line_error(err) and name in err, err
        assert snapshot(tmp_path) == before


def test_a_finished_run_named_like_an_incomplete_sibling_is_not_removed(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert run("run", "schooner", "--only", "radial", "--cells", "20", "--out", "q.incomplete", capsys=capsys)[0] == 0
    before = snapshot(tmp_path / "q.incomplete")
    code, err = radial_run("q", capsys=capsys)
    assert code == 0 and snapshot(tmp_path / "q.incomplete") == before
    assert "removed" not in capsys.readouterr().out


def test_an_edited_output_file_counts_as_the_users(tmp_path, monkeypatch, capsys):
    """report.md edited after the run, or a marker copied from elsewhere that names the user's
    file: the file no longer matches what compare wrote (size and time), so it is kept."""
    monkeypatch.chdir(tmp_path)
    assert radial_run("o", capsys=capsys)[0] == 0
    report = tmp_path / "o" / "report.md"
    report.write_text(report.read_text() + "\nmy remark about the dome\n")
    before = snapshot(tmp_path)
    code, err = radial_run("o", capsys=capsys)
    assert code == 2 and one_line_error(err) and "report.md" in err and "changed" in err
    assert snapshot(tmp_path) == before
    # a marker copied into a user's folder, naming the user's file
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("mine")
    m = json.loads((tmp_path / "o" / MARKER).read_text())
    m["files"]["notes.txt"] = m["files"]["metrics.json"]
    (tmp_path / "mine" / MARKER).write_text(json.dumps(m))
    before = snapshot(tmp_path / "mine")
    code, err = radial_run("mine", capsys=capsys)
    assert code == 2 and "notes.txt" in err and snapshot(tmp_path / "mine") == before


def test_a_closed_stdout_does_not_lose_the_outputs(tmp_path):
    """`compare run ... | head -1`: the reader goes away after the first line; the run goes on
    and writes its outputs (once: exit 2, 'Broken pipe', nothing written)."""
    r = subprocess.run(f'"{sys.executable}" -m compare.cli run sand-404 --only radial --cells 20 --out bp | head -1',
                       shell=True, cwd=tmp_path, capture_output=True, text=True, timeout=300,
                       env=dict(os.environ, PYTHONPATH=str(Path(__file__).parents[1])))
    assert r.stdout.startswith("radial model") and r.stderr == "", r.stderr
    assert json.loads((tmp_path / "bp" / "metrics.json").read_text())["radial"]["outcome"] == "ejection"


def test_a_symbolic_link_loop(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    code, err = radial_run("loop", capsys=capsys)
    assert code == 2 and one_line_error(err) and "loop" in err


def test_a_mount_point_is_refused_before_the_work(tmp_path):
    """compare run replaces its folder as a whole, which a mount point cannot be: refused at
    once (once: exit 2 'Device or resource busy' after the whole computation)."""
    if not ROOT or subprocess.run(["unshare", "-m", "true"], capture_output=True).returncode != 0:
        pytest.skip("needs root and a private mount namespace to mount a folder")
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    sh = f'mount -t tmpfs tmpfs "{mnt}" && cd "{tmp_path}" && "$@"'
    r = subprocess.run(["unshare", "-m", "--propagation", "private", "sh", "-c", sh, "sh", sys.executable, "-m",
                        "compare.cli", "run", "sand-404", "--only", "radial", "--cells", "20", "--out", "mnt"],
                       capture_output=True, text=True, timeout=300,
                       env=dict(os.environ, PYTHONPATH=str(Path(__file__).parents[1])))
    assert r.returncode == 2 and "mount point" in r.stderr and "radial model" not in r.stdout, (r.stdout, r.stderr)
