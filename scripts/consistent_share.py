"""The inter-ray force's share of the pressure (C6) put into the consistent variant, a study in
a patched copy of the package (scripts/consistent_share.patch; the shipped variant leaves the
share out, docs/theory.md, "Pressure (C6)"): with it lagged a step, relaxed in time, smoothed in
theta, iterated within the step, or solved by Newton with backtracking. R+ at three Courant
numbers says whether each form converges in time (docs/validation.md, "The pressure along the
rays, point by point").

    python scripts/consistent_share.py [--quick]

The patch keeps the share `dps` of each point in the state, adds it to the point pressure of
(C6), and updates it after the returns from the half nodes' tau (the formula of
radial.consistent.inter_ray_pressure_share, in numba); the environment picks the form:
SHARE_OMEGA (the lag's relaxation factor a step, 1: plain lag), SHARE_TAUR (a relaxation time
[s] instead), SHARE_AT_RADIUS (1: the theta-derivative at the point's radius, as the continuum's
balance has it, instead of at its label, the kernel's own (C5); the `at` of
inter_ray_pressure_share), SHARE_SMOOTH (1-2-1 passes in theta), SHARE_ITERS (iterations within the step),
SHARE_NEWTON (Newton on x - S(tau(x)) = 0, block-tridiagonal Jacobian, with backtracking),
SHARE_CHECK (a step at which to compare the Jacobian with finite differences: the column of
node I0, point Q0, or with I0=-1 a random direction; with SHARE_NEWTON), e.g.

    SHARE_CHECK=300 I0=5 Q0=2 SHARE_NEWTON=1 SHARE_ITERS=2 PYTHONPATH=<the patched copy> python -c ...
"""
import argparse
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _study import ROOT, indices, patched_package, run  # noqa: E402

CASES = (("sand-404", 0.1, 1.0), ("sand-404", 0.078, 1.0), ("sand-404", 0.078, 0.5), ("schooner", 135.0, 0.45),
         ("schooner", 108.0, 0.6))
RUN = """
import sys, radial
from radial import solver
cases, cfl = %r, %r
out = []
for base, H, k in cases:
    sc = radial.load_scene(base).replace(**{"charge.depth": H, "medium.friction": k, "model.variant": "consistent"})
    r = radial.solve(sc, 200, cfl=cfl)
    out.append(f"{r.crater_radius:.4g} m" if r.outcome == "ejection" else f"{r.outcome} at {r.breakdown_time:.3g} s")
st = solver._last_cs.dnew[0]
extra = ""
if st[0] > 0:
    extra = f" (last case: {st[1] / st[0]:.1f} iterations a step, the residual at the step's end {st[3] / st[0]:.2g} x (p1 + 1) on average, {st[2]:.2g} at most)"
print(" | ".join(out) + " |" + extra)
"""
FORMS = [  # (label, environment, sand only, cfls)
    ("as shipped: the share left out", {}, False, (0.75, 0.3, 0.1)),
    ("lagged a step", {"SHARE_OMEGA": "1"}, False, (0.75, 0.3, 0.1)),
    ("lagged, smoothed in theta (4 passes of 1-2-1)", {"SHARE_OMEGA": "1", "SHARE_SMOOTH": "4"}, False, (0.75, 0.3, 0.1)),
    ("relaxed over 0.2 ms", {"SHARE_TAUR": "2e-4"}, True, (0.75, 0.3, 0.1)),
    ("relaxed over 1 ms", {"SHARE_TAUR": "1e-3"}, True, (0.75, 0.3, 0.1)),
    ("at the radius, lagged a step", {"SHARE_AT_RADIUS": "1", "SHARE_OMEGA": "1"}, False, (0.75, 0.3, 0.1)),
    ("at the radius, relaxed over 1 ms", {"SHARE_AT_RADIUS": "1", "SHARE_TAUR": "1e-3"}, True, (0.75, 0.3, 0.1)),
    ("iterated within the step (damped 0.5, 30 iterations)", {"SHARE_ITERS": "30", "SHARE_OMEGA": "0.5"}, None, (0.75,)),
    ("Newton with backtracking (10 iterations)", {"SHARE_ITERS": "10", "SHARE_NEWTON": "1"}, None, (0.75,)),
]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="cfl 0.75 only")
    ap.add_argument("--forms", default=None, help="the forms to run, their indices in FORMS, comma-separated")
    a = ap.parse_args(argv)
    forms = FORMS if a.forms is None else [FORMS[i] for i in indices(a.forms, len(FORMS), "--forms")]
    with patched_package(patch=ROOT / "scripts" / "consistent_share.patch") as (tmp, base_env):
        print("| the share | cfl | " + " | ".join(f"{b} H {H:g}, k {k:g}" for b, H, k in CASES) + " |")
        print("|---|---|" + "---|" * len(CASES))
        for label, env, sand_only, cfls in forms:
            cases = CASES[:3] if sand_only else CASES[:1] if sand_only is None else CASES
            for cfl in (cfls[:1] if a.quick else cfls):
                e = {**base_env, **env}
                r = subprocess.run([sys.executable, "-c", RUN % (cases, cfl)], env=e, cwd=tmp, capture_output=True,
                                   text=True)
                line = r.stdout.strip().splitlines()[-1] if r.returncode == 0 else f"failed: {r.stderr.strip()[-200:]}"
                cells, _, extra = line.rpartition("|")
                pad = " | -" * (len(CASES) - len(cases))
                print(f"| {label} | {cfl:g} | {cells.strip()}{pad} |{extra}", flush=True)


if __name__ == "__main__":
    run(main)
