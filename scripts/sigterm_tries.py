"""SIGTERM to `compare run sand-404 --resolution coarse` at given delays after the radial
summaries, each with a cold numba cache (a new NUMBA_CACHE_DIR), as CI's fresh clone has it:
the exit status and whether stderr holds a traceback (docs/limits.md, "Interrupts").

    python scripts/sigterm_tries.py 0.8 1.0 1.2 1.4 2.0

Each try first writes a finished `--only radial` run into the output folder (so an
interrupted run goes beside it, as <out>.incomplete), in a temporary folder of its own.
"""
import os
import signal
import subprocess
import sys
import tempfile
import time


def one(delay):
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "NUMBA_CACHE_DIR": os.path.join(tmp, "cache-a")}
        subprocess.run([sys.executable, "-m", "compare", "run", "sand-404", "--only", "radial", "--cells", "50",
                        "--out", "done"], cwd=tmp, env=env, capture_output=True, check=True)
        env["NUMBA_CACHE_DIR"] = os.path.join(tmp, "cache-b")             # cold again
        p = subprocess.Popen([sys.executable, "-m", "compare", "run", "sand-404", "--resolution", "coarse",
                              "--out", "done"], cwd=tmp, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
        seen = False
        for line in p.stdout:                       # the consistent variant's summary ends with its wall time
            seen = seen or "radial (consistent) model" in line
            if seen and "wall time" in line:
                break
        time.sleep(delay)
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=600)
        return p.returncode, "Traceback" in err, "internal error" in err


if __name__ == "__main__":
    print("delay [s] | exit status | traceback | internal error")
    for d in map(float, sys.argv[1:] or ["1.0", "1.4", "2.0"]):
        code, tb, internal = one(d)
        print(f"{d:g} | {code} | {tb} | {internal}", flush=True)
