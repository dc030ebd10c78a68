"""`python -m compare` is the `compare` program."""
import subprocess
import sys


def test_python_m_compare_is_the_program(tmp_path):
    r = subprocess.run([sys.executable, "-m", "compare", "--help"], cwd=tmp_path, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    for cmd in ("run", "convergence", "sweep", "decompose", "calibrate", "list"):
        assert cmd in r.stdout
    bad = subprocess.run([sys.executable, "-m", "compare", "run", "no-such-scene"], cwd=tmp_path, capture_output=True,
                         text=True, timeout=120)
    assert bad.returncode == 2 and "no-such-scene" in bad.stderr and "Traceback" not in bad.stderr
