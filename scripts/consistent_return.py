"""The consistent variant with a radial return of its normal mode, a study in a patched copy of
the package (the shipped kernel is unchanged). docs/validation.md, "The pressure along the rays,
point by point", says why.

As shipped, `normal_return` finds sigma_n with the partners' tau held at their elastic trial. Where
that trial alone is beyond the yield stress it gives sigma_n = 0 and the full yield stress, and
sigma_n stays there: the shear keeps the whole capacity, and the point pressure (C6) loses the
normal deviator's share. The radial return scales the whole trial deviator by one factor,
sigma_n = b s_trial with b = y / sqrt(s_trial^2 / 2 + tau_trial^2) and y = Y0 - a sigma_n (the
point's own share of the pressure, as shipped): sigma_n = Y0 s_trial / (J + a s_trial). The half
nodes' shear return is a radial return already; a third form scales it by the mean of its two
nodes' factors instead, so that both modes at a point share one factor; a fourth leaves the
point's own share of the pressure out of the radial return (a = 0), to see how much it weighs.

    python scripts/consistent_return.py            # 5 cases at cfl 0.75 and 0.3, then the validity map
    python scripts/consistent_return.py --fields   # the sand cases point by point under the radial return (5 min;
                                                   # docs/data/consistent-fields-radial-return.json)
"""
import argparse
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _study import ROOT, patched_package, run  # noqa: E402
CALL = "s, y = normal_return(st, t2, c + k * p, k * (a_loc + 0.5 * SQRT6 * wq))"
RADIAL = "s, y = _radial_normal_return(st, t2, c + k * p, k * (a_loc + 0.5 * SQRT6 * wq))"
ANCHOR = '@njit(cache=True, fastmath=FAST, error_model="numpy")\ndef _stresses('
FUNCTION = '''@njit(cache=True, fastmath=FAST, error_model="numpy")
def _radial_normal_return(st, t2, Y0, a):
    J = math.sqrt(0.5 * st * st + t2)
    y = Y0 - a * st
    if y > 0.0 and J <= y:
        return st, y
    den = J + a * st
    if Y0 <= 0.0 or den <= 0.0:
        return 0.0, 0.0
    s = Y0 * st / den
    y = Y0 - a * s
    return s, (y if y > 0.0 else 0.0)


'''
# the co-located form: the half nodes' tau scaled by the mean of the two nodes' factors b
# (one factor at a point) instead of by its own return
CO = [('ConsState = namedtuple("ConsState", "P rq sn tau snt taut Yn")',
       'ConsState = namedtuple("ConsState", "P rq sn tau snt taut Yn bn")'),
      (RADIAL, RADIAL + """
                J0 = math.sqrt(0.5 * st * st + t2)
                cs.bn[i, q] = (s / st) if st != 0.0 else (y / J0 if J0 > y else 1.0)"""),
      ("""                cs.Yn[i, q] = y if y > 0.0 else 0.0
""", """                cs.Yn[i, q] = y if y > 0.0 else 0.0
                cs.bn[i, q] = 1.0
"""),
      ("            b = yield_scale(math.sqrt(s2), tt, Y)", "            b = 0.5 * (cs.bn[j, q] + cs.bn[j + 1, q])")]
CASES = (("sand-404", 0.1, 1.0), ("sand-404", 0.078, 1.0), ("sand-404", 0.078, 0.5), ("schooner", 135.0, 0.45),
         ("schooner", 108.0, 0.6))
RUN = """
import json, sys
sys.path.insert(0, %r)
import radial
from validity_map import key, scene_of, variants
cases = %r or list(variants())
out = {}
for cfl in %r:
    for base, H, k in cases:
        r = radial.solve(scene_of(base, H, k).replace(**{"model.variant": "consistent"}), 200, cfl=cfl)
        out[f"{key(base, H, k)}|{cfl:g}"] = [r.outcome, r.crater_radius, r.breakdown_time]
print(json.dumps(out))
"""


HISTORIES = """
import json, sys
import numpy as np
sys.path.insert(1, %r)
import fem2d, radial
from validity_map import key, scene_of
fields = json.load(open(%r))
print("| case | apex rise [m] | t: variant / fem2d [s] | cavity volume: variant / fem2d [m^3] | "
      "gas pressure: variant / fem2d [Pa] | p within 30 deg: variant / fem2d [Pa] |")
print("|---|---|---|---|---|---|")
for base, H, k in %r:
    hv = radial.solve(scene_of(base, H, k).replace(**{"model.variant": "consistent"}), 200, history=True).history
    hf = fem2d.solve(scene_of(base, H, k), "coarse", kinematics="radial", cone="scene", progress=False).history
    for r in fields[key(base, H, k)]["rows"]:
        if r["band"] != "0-30":
            continue
        tv, tf = r["t"], r["t_fem"]
        v = [float(np.interp(tv, hv["time"], hv[c])) for c in ("cavity_volume", "cavity_pressure")]
        f = [float(np.interp(tf, hf["time"], hf[c])) for c in ("cavity_volume", "cavity_pressure")]
        print(f"| {base} H {H:g}, k {k:g} | {r['rise']:.3g} | {tv:.4g} / {tf:.4g} | {v[0]:.3g} / {f[0]:.3g} | "
              f"{v[1]:.3g} / {f[1]:.3g} | {r['p_var']:.4g} / {r['p_fem']:.4g} |", flush=True)
"""


RADIAL_RETURN = [(CALL, RADIAL), (ANCHOR, FUNCTION + ANCHOR)]
PATCHES = {False: [], True: RADIAL_RETURN, "co-located": RADIAL_RETURN + CO,
           "no own share": [(CALL, RADIAL.replace("k * (a_loc + 0.5 * SQRT6 * wq))", "0.0)")),
                            (ANCHOR, FUNCTION + ANCHOR)]}


def fields(cases=(0, 1, 2), out=ROOT / "docs" / "data" / "consistent-fields-radial-return.json", extra=()):
    """consistent_fields.py --match rise in the patched copy (the radial return), then the cavity's
    volume and gas pressure of both models at the matched rises. `extra`: more arguments of
    consistent_fields.py (e.g. ("--fractions", "0.05,0.1"))."""
    with patched_package(RADIAL_RETURN) as (tmp, env):
        subprocess.run([sys.executable, str(ROOT / "scripts" / "consistent_fields.py"), "--match", "rise", "--cases",
                        ",".join(map(str, cases)), "--out", str(out), *extra], cwd=tmp, env=env, check=True)
        picked = [CASES[i] for i in cases]
        subprocess.run([sys.executable, "-c", HISTORIES % (str(ROOT / "scripts"), str(out), picked)], cwd=tmp, env=env,
                       check=True)


def solve_in_copy(patched, cases, cfls):
    with patched_package(PATCHES[patched]) as (tmp, env):
        r = subprocess.run([sys.executable, "-c", RUN % (str(ROOT / "scripts"), cases, cfls)], cwd=tmp, env=env,
                           capture_output=True, text=True, check=True)
        return json.loads(r.stdout.strip().splitlines()[-1])


def word(v):
    return f"{v[1]:.4g} m" if v[0] == "ejection" else f"{v[0]} at {v[2]:.3g} s"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fields", action="store_true",
                    help="the sand cases point by point under the radial return (docs/data/consistent-fields-radial-return.json)")
    if ap.parse_args(argv).fields:
        return fields()
    split = json.load(open(ROOT / "docs" / "data" / "consistent-split.json"))
    full = json.load(open(ROOT / "docs" / "data" / "validity-map.json"))["fem2d"]
    print("| the normal return | cfl | " + " | ".join(f"{b} H {H:g}, k {k:g}" for b, H, k in CASES) + " |")
    print("|---|---|" + "---|" * len(CASES))
    for label, patched in (("as shipped (the partner's trial held)", False), ("radial (one factor)", True),
                           ("radial, the shear scaled by the nodes' factor", "co-located"),
                           ("radial, without the point's own share of the pressure (a = 0)", "no own share")):
        res = solve_in_copy(patched, list(CASES), (0.75, 0.3))
        for cfl in (0.75, 0.3):
            print(f"| {label} | {cfl:g} | " + " | ".join(word(res[f"{b}|{H:g}|{k:g}|{cfl:g}"]) for b, H, k in CASES) + " |")
    print("| fem2d, radial kinematics + cone (docs/data/consistent-split.json) | | " + " | ".join(
        word([split[f"{b}|{H:g}|{k:g}"]["outcome"], split[f"{b}|{H:g}|{k:g}"].get("crater_radius", 0),
              split[f"{b}|{H:g}|{k:g}"].get("breakdown_time", 0)]) for b, H, k in CASES) + " |")
    print()
    import numpy as np
    for label, patched in (("as shipped", False), ("radial return", True)):
        res = solve_in_copy(patched, None, (0.75,))
        for ref_name, ref in (("the continuum on the same rays", split), ("the full reference", full)):
            for base in ("sand-404", "schooner", None):
                errs, false_cam, false_ej = [], 0, 0
                for kk, v in res.items():
                    b = kk.split("|")[0]
                    if base not in (None, b):
                        continue
                    r = ref.get(kk.rsplit("|", 1)[0], {})
                    if r.get("outcome") == "ejection" and v[0] == "ejection":
                        errs.append(v[1] / r["crater_radius"] - 1)
                    elif r.get("outcome") == "ejection":
                        false_cam += 1
                    elif v[0] == "ejection" and r.get("outcome") == "camouflet":
                        false_ej += 1
                e = np.array(errs)
                print(f"{label} against {ref_name}, {base or 'all'}: n {e.size}, mean {e.mean():+.1%}, "
                      f"mean |.| {np.abs(e).mean():.1%}, range {e.min():+.1%} to {e.max():+.1%}; "
                      f"camouflet where it ejects: {false_cam}; ejects where it is a camouflet: {false_ej}", flush=True)


if __name__ == "__main__":
    run(main)
