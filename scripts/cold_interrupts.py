"""Ctrl-C to a pool sweep (`compare sweep ... --workers 2`) at random delays, each try with a
cold numba cache (a new NUMBA_CACHE_DIR) as CI's fresh clone has it, so that many signals land
while the main process compiles the kernels before the fork: the exit status, and whether
stderr holds a traceback or an internal error (docs/limits.md, "Interrupts").

    python scripts/cold_interrupts.py 16 1.5 3.5 5     # tries, shortest and longest delay (s), seed
"""
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SPEC = ('base = "schooner"\nmodels = ["radial"]\ncells = 1000\n[vary]\n"medium.friction" = [0.3, 0.9]\n'
        '"charge.depth" = [90.0, 130.0]\n[design]\nkind = "lhs"\nsamples = 200\nseed = 3\n')


def one(delay):
    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp) / "pool.toml"
        spec.write_text(SPEC)
        env = {**os.environ, "NUMBA_CACHE_DIR": os.path.join(tmp, "cache")}
        p = subprocess.Popen([sys.executable, "-m", "compare.cli", "sweep", str(spec), "--out", str(Path(tmp) / "sw"),
                              "--workers", "2"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             start_new_session=True, stdin=subprocess.DEVNULL, env=env)
        time.sleep(delay)
        os.killpg(p.pid, signal.SIGINT)
        _, err = p.communicate(timeout=60)
        return p.returncode, err


def main():
    n, lo, hi = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
    rng = random.Random(int(sys.argv[4]) if len(sys.argv) > 4 else 1)
    bad = 0
    for k in range(n):
        delay = rng.uniform(lo, hi)
        rc, err = one(delay)
        ok = rc == 130 and "Traceback" not in err and "internal error" not in err
        bad += not ok
        last = err.strip().splitlines()[-1] if err.strip() else ""
        print(f"try {k}: {delay:.2f} s, status {rc}, {'ok' if ok else 'BAD'}: {last[:120]}", flush=True)
        if not ok:
            print(err, flush=True)
    print(f"{bad} of {n} tries not as the docs say")


if __name__ == "__main__":
    main()
