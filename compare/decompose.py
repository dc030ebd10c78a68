"""`compare decompose SCENE`: the gap between the radial model and the fem2d reference, split
into named parts.

fem2d runs with the switches that turn the continuum into the radial model one assumption at
a time (fem2d.solve's keyword arguments), each link of the chain adding one switch to the
previous link's:

    0  fem2d reference               kinematics="free", deviator="full", cone=None,
                                     overburden=True, initial="field" (the defaults)
    1  radial kinematics             kinematics="radial"
    2  + ray shear                   deviator="ray-shear"
    3  + cone theta0                 cone=model.theta_max_deg
    4  + no overburden               overburden=False
    5  + point-mass start            initial="point-mass"
    6  radial model (paper)          radial.solve, model.variant = "paper"

and beside the chain two rows: (a) fem2d with the consistent variant's assumptions
(kinematics="radial", deviator="full", cone=theta0, overburden=True) and (b) the radial
model's consistent variant.

For each link: R+, the final radius, the breakdown time, the outcome, the wall time, and its
part of the gap, (R+_k - R+_(k-1)) / R+_0 in percentage points; the parts add up to the total
gap R+_6 / R+_0 - 1 by construction (the sum and its difference from the total are recorded
and checked against TOLERANCE_PP). The dome profile of each link at the breakdown rise (and at
H/6, H/3, H/2), and its largest difference from link 0's, divided by H.

A link is *failed* when it has no answer: an exception out of the solver, or the outcome
"failed", "timeout", "step_limit" (or "interrupted"). Its R+ is undefined, and so are its
part and the next link's; the other parts are still given, the sum is over the defined parts
only and is marked incomplete; the outputs are written all the same and the command ends
with exit status 1 (DECOMPOSITION_FAILED). A link without a crater (a camouflet or a fallback,
R+ = 0) has an answer: its part is defined (and said), unless it is the reference link 0,
whose R+ divides every part (then every part is undefined, exit status 1).

Outputs (compare.outputs.InPlace, the policy of every command): decompose.json (every number,
the switches of each link, the commit), decompose.md (the table, ready to paste into docs),
decompose.csv (a row a link) and decompose.png (R+ along the chain as a waterfall, and the
dome profiles). The three text files are rewritten as each link finishes, so Ctrl-C keeps the
finished links (decompose.json says "complete": false) and ends with status 130.
"""
from __future__ import annotations

import csv
import dataclasses
import inspect
import io
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

import radial
from radial import _signals
from radial.problem import rise_label

from .errors import EnvironmentFailure
from .match import profile_difference
from .names import DECOMPOSE_RESOLUTION, MODEL_LABELS, radial_scene
from .timing import timed

__all__ = ["SWITCHES", "Link", "chain", "run_decompose", "decomposition", "table", "TOLERANCE_PP",
           "DECOMPOSITION_FAILED"]

# fem2d.solve's switches and their defaults (the full continuum)
SWITCHES = {"kinematics": "free", "deviator": "full", "cone": None, "overburden": True, "initial": "field"}
TOLERANCE_PP = 2.0            # the parts must add up to the total gap within this (percentage points)
DECOMPOSITION_FAILED = 1      # the exit status when a part is undefined (a failed link, no reference crater)
ANSWERED = ("ejection", "fallback", "camouflet")       # outcomes with an R+ (0 for the last two)
RISES = (1 / 6, 1 / 3, 1 / 2)


@dataclasses.dataclass
class Link:
    """One row of the decomposition: what runs (fem2d with `switches`, or a radial variant)."""

    key: str              # a short name: "reference", "kinematics", ..., "radial", "consistent-fem2d", ...
    label: str            # the row's name in the table
    model: str            # "fem2d", "radial" or "radial_consistent"
    switches: dict        # fem2d: every switch's value; radial: variant and cells
    added: str            # what this link changes, in words
    chain: bool = True    # a link of the chain (False: a row beside it)


def chain(scene, cells=200) -> list[Link]:
    """The links of the chain (0 to 6) and the two rows beside it, in the table's order."""
    theta0 = float(scene["model.theta_max_deg"])
    steps = [("reference", "fem2d reference", {}, "the full continuum (fem2d's defaults)"),
             ("kinematics", "radial kinematics", {"kinematics": "radial"}, "kinematics = radial"),
             ("deviator", "+ ray shear", {"deviator": "ray-shear"}, "deviator = ray-shear"),
             ("cone", "+ cone theta0", {"cone": theta0}, f"cone = {theta0:g} deg (model.theta_max_deg)"),
             ("overburden", "+ no overburden", {"overburden": False}, "overburden = False"),
             ("initial", "+ point-mass start", {"initial": "point-mass"}, "initial = point-mass")]
    links, sw = [], dict(SWITCHES)
    for key, label, change, added in steps:
        sw = {**sw, **change}
        links.append(Link(key, label, "fem2d", dict(sw), added))
    links.append(Link("radial", "radial model (paper)", "radial", {"variant": "paper", "cells": cells},
                      f"radial.solve, model.variant = paper, {cells} cells"))
    links.append(Link("consistent-fem2d", "fem2d, the consistent variant's assumptions", "fem2d",
                      {**SWITCHES, "kinematics": "radial", "cone": theta0},
                      f"kinematics = radial, cone = {theta0:g} deg (deviator full, overburden on)", chain=False))
    links.append(Link("radial_consistent", "radial model (consistent)", "radial_consistent",
                      {"variant": "consistent", "cells": cells},
                      f"radial.solve, model.variant = consistent, {cells} cells", chain=False))
    return links


def commit() -> str | None:
    """The git commit of the source tree compare runs from (None outside a git checkout), with
    '-dirty' when it has uncommitted changes."""
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=10)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10)
        return head.stdout.strip() + ("-dirty" if dirty.returncode == 0 and dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def check_switches(mesh="conformal"):
    """fem2d.solve must take the switches, and the mesh when it is not the default
    (EnvironmentFailure, exit 2, before any work)."""
    import fem2d
    params = inspect.signature(fem2d.solve).parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return
    needed = (*SWITCHES, *(("mesh",) if mesh != "conformal" else ()))
    missing = [k for k in needed if k not in params]
    if missing:
        raise EnvironmentFailure(f"compare decompose: this fem2d.solve has no switch {', '.join(missing)} "
                                 f"(it needs fem2d.solve(..., {', '.join(f'{k}=' for k in needed)}))")


def profile_rises(scene):
    """The apex rises (fractions of H) at which each link keeps the dome: H/6, H/3, H/2 below the
    breakdown rise, and the breakdown rise itself."""
    br = float(scene["model.breakdown_rise"])
    return tuple(sorted({f for f in RISES if f < br - 1e-12} | {br}))


def _solve(link, scene, resolution, rises, mesh="conformal"):
    """Run one link: (result, wall time). mesh: fem2d's mesh lines (fem2d.solve's mesh)."""
    if link.model == "fem2d":
        import fem2d
        kw = {k: v for k, v in link.switches.items() if v != SWITCHES[k]}     # the defaults are not passed
        if mesh != "conformal":
            kw["mesh"] = mesh
        res = fem2d.solve(scene, resolution=resolution, profile_rises=rises, **kw)
        return res, float(res.wall_time)
    s = radial_scene(scene, link.model)
    cells = link.switches["cells"]
    radial.solve(s, cells=cells)                                  # the compiled kernel loaded
    wall, _ = timed(lambda: radial.solve(s, cells=cells))
    res = radial.solve(s, cells=cells, profiles=True, profile_rises=rises)
    return res, wall


def _record(link, index, res=None, wall=None, error=None, mesh="conformal"):
    """A link's entry of decompose.json (without the parts, see decomposition). mesh: the mesh
    lines the link was asked to run on (fem2d links; the result's own record wins)."""
    e = {"index": index, "key": link.key, "label": link.label, "model": link.model, "chain": link.chain,
         "added": link.added, "switches": dict(link.switches)}
    if link.model == "fem2d":
        e["mesh"] = mesh
    if res is None:
        e.update(outcome="error", error=error, crater_radius=None, crater_radius_final=None, breakdown_time=None,
                 apex_velocity=None, wall_time=wall, profiles=[])
        return e
    e.update(outcome=res.outcome, crater_radius=float(res.crater_radius),
             crater_radius_final=float(res.crater_radius_final), breakdown_time=float(res.breakdown_time),
             apex_velocity=float(res.apex_velocity), wall_time=float(wall), steps=int(getattr(res, "steps", 0) or 0),
             notes=list(getattr(res, "notes", []) or []),
             profiles=[{"label": p.label, "time": float(p.time), "rise": float(p.rise),
                        "x": np.asarray(p.x, float).tolist(), "z": np.asarray(p.z, float).tolist()}
                       for p in (getattr(res, "profiles", None) or []) if not p.label.startswith("t=")])
    if link.model == "fem2d":
        e.update(dofs=int(getattr(res, "dofs", 0) or 0), volume_drift=float(getattr(res, "volume_drift", math.nan)),
                 mesh=str(getattr(res, "mesh", mesh)))
        used = getattr(res, "switches", None)          # what fem2d says it ran with (FemResult.switches)
        if isinstance(used, dict):
            e["switches_used"] = dict(used)
            if any(used.get(k) != v for k, v in link.switches.items()):
                e["remark"] = f"fem2d ran with {used}, not the link's {link.switches}"
    if error:
        e["error"] = error
    return e


class _P:
    def __init__(self, d):
        self.label, self.time, self.x, self.z = d["label"], d["time"], np.asarray(d["x"]), np.asarray(d["z"])


def decomposition(entries, H, breakdown_label):
    """Add to the entries (in table order, link 0 first) their parts and profile differences;
    returns the summary: total gap, sum of the parts, their difference, and what is undefined."""
    by_index = {e["index"]: e for e in entries}
    ref = by_index.get(0)
    undefined = []

    def answered(e):
        return e is not None and e["outcome"] in ANSWERED and e["crater_radius"] is not None
    R0 = ref["crater_radius"] if answered(ref) else None
    if ref is None:
        undefined.append("link 0 (the fem2d reference) did not run")
    elif R0 is None:
        undefined.append(f"link 0 (the fem2d reference) failed ({ref['outcome']}"
                         + (f": {ref['error']}" if ref.get("error") else "") + ")")
    elif R0 <= 0:
        undefined.append(f"link 0 (the fem2d reference) has no crater ({ref['outcome']}, R+ = 0): no part is defined")
        R0 = None
    chain_links = sorted((e for e in entries if e["chain"]), key=lambda e: e["index"])
    n_chain = max((e["index"] for e in entries if e["chain"]), default=0)
    for e in entries:
        e["vs_reference_pp"] = (100.0 * (e["crater_radius"] / R0 - 1.0)
                                if R0 and answered(e) else None)
        e["part_pp"] = None
        e["no_crater"] = answered(e) and e["crater_radius"] == 0.0
        if e["no_crater"]:
            e.setdefault("remark", f"no crater ({e['outcome']}): R+ = 0")
        if not answered(e):
            e["remark"] = f"failed ({e['outcome']}" + (f": {e['error']}" if e.get("error") else "") + "): R+ undefined"
    for e in chain_links:
        k = e["index"]
        if k == 0:
            continue
        prev = by_index.get(k - 1)
        if R0 and answered(e) and answered(prev):
            e["part_pp"] = 100.0 * (e["crater_radius"] - prev["crater_radius"]) / R0
            same = ("crater_radius", "breakdown_time", "apex_velocity", "steps")
            if e["model"] == prev["model"] == "fem2d" and all(e.get(q) == prev.get(q) for q in same):
                e.setdefault("remark", f"the same run as link {k - 1} to the last digit (R+, breakdown time, "
                                       "apex velocity, steps): this switch changes nothing for this scene")
        else:
            who = [f"link {j}" for j, x in ((k - 1, prev), (k, e)) if not answered(x)]
            if R0:
                undefined.append(f"the part of link {k} ({e['label']}): {' and '.join(who)} has no R+")
    missing = [k for k in range(n_chain + 1) if k not in by_index]
    for k in missing:
        undefined.append(f"link {k} did not run")
    parts = [e["part_pp"] for e in chain_links if e["index"] > 0]
    last = by_index.get(n_chain)
    total = 100.0 * (last["crater_radius"] / R0 - 1.0) if R0 and answered(last) else None
    s = float(sum(p for p in parts if p is not None)) if R0 else None
    diff = (s - total) if (s is not None and total is not None) else None
    complete = not undefined and all(p is not None for p in parts)
    # the dome profiles against link 0's
    ref_profiles = {p["label"]: _P(p) for p in (ref["profiles"] if ref else [])}
    for e in entries:
        d = {}
        for p in e["profiles"]:
            q = ref_profiles.get(p["label"])
            if q is not None:
                d[p["label"]] = profile_difference(_P(p), q, H)["max_over_H"]
        e["profile_diff_over_H"] = d
        e["profile_max_diff_over_H"] = max(d.values()) if d else None
        e["profile_diff_at_breakdown_over_H"] = d.get(breakdown_label)
    ok = complete and diff is not None and abs(diff) < TOLERANCE_PP
    if complete and diff is not None and abs(diff) >= TOLERANCE_PP:
        undefined.append(f"the parts add up to {s:+.3f} pp, the total gap is {total:+.3f} pp: "
                         f"{abs(diff):.3f} pp apart (more than {TOLERANCE_PP:g} pp)")
    return {"total_gap_pp": total, "sum_of_parts_pp": s, "difference_pp": diff, "tolerance_pp": TOLERANCE_PP,
            "status": "ok" if ok else "undefined", "undefined": undefined,
            "reference_crater_radius": R0}


# -- the written outputs -------------------------------------------------------------------

def _f(x, spec=".4g"):
    return "-" if x is None else format(x, spec)


def _pp(x):
    return "-" if x is None else f"{x:+.2f}"


def _row_id(e):
    return str(e["index"]) if e["chain"] else "abcdefgh"[e["index"] - 7] if e["index"] >= 7 else str(e["index"])


def table(d) -> str:
    """decompose.md: the table of the links and the sum of the parts."""
    es, sm = d["links"], d["summary"]
    res = d["resolution"]
    res_text = res if isinstance(res, str) else "custom mesh " + ", ".join(f"{k} = {v:g}" for k, v in res.items())
    if d.get("mesh", "conformal") != "conformal":
        res_text += f", mesh lines {d['mesh']} (fem2d.solve's mesh = {d['mesh']!r}, every fem2d link)"
    L = [f"# Decomposition of the radial model's gap: {d['scene']}", "",
         f"fem2d at {res_text}, the radial model at {d['cells']} cells. Each link of the chain adds one switch of "
         "fem2d.solve to the previous link's; the part of link k is (R+_k - R+_(k-1)) / R+_0, in percentage points "
         f"of the reference's R+, so that the parts add up to the total gap R+_radial / R+_fem2d - 1. Profile "
         f"difference: the largest difference of the dome surface from link 0's at the breakdown rise "
         f"({d['breakdown_label']}) and at H/6, H/3, H/2, divided by H = {d['H']:g} m.", "",
         "| # | link | switch added | outcome | R+ [m] | R_final [m] | breakdown [s] | wall [s] | part [pp] | "
         "R+/R+_0 - 1 [pp] | profile diff / H |",
         "|---|---|---|---|---|---|---|---|---|---|---|"]

    def row(e):
        wall = e.get("wall_time")
        return (f"| {_row_id(e)} | {e['label']} | {e['added']} | {e['outcome']} | {_f(e['crater_radius'])} | "
                f"{_f(e['crater_radius_final'])} | {_f(e['breakdown_time'])} | {_f(wall, '.3g')} | "
                f"{_pp(e['part_pp']) if e['chain'] and e['index'] > 0 else '-'} | {_pp(e['vs_reference_pp'])} | "
                f"{_f(e['profile_max_diff_over_H'], '.3g')} |")
    L += [row(e) for e in es if e["chain"]]
    L.append(f"| | **sum of the parts** | | | | | | | **{_pp(sm['sum_of_parts_pp'])}** | | |")
    L.append(f"| | **total gap** R+_6 / R+_0 - 1 | | | | | | | **{_pp(sm['total_gap_pp'])}** | | |")
    extra = [e for e in es if not e["chain"]]
    if extra:
        L.append("| | *beside the chain* | | | | | | | | | |")
        L += [row(e) for e in extra]
    L.append("")
    if sm["status"] == "ok":
        L.append(f"Total gap R+_radial / R+_fem2d - 1 = {_pp(sm['total_gap_pp'])} pp; the parts add up to "
                 f"{_pp(sm['sum_of_parts_pp'])} pp (difference {abs(sm['difference_pp']):.2g} pp, within "
                 f"{sm['tolerance_pp']:g} pp).")
    else:
        L.append(f"**The decomposition is not complete.** Total gap {_pp(sm['total_gap_pp'])} pp; the defined parts "
                 f"add up to {_pp(sm['sum_of_parts_pp'])} pp.")
        L += [f"- {u}" for u in sm["undefined"]]
    remarks = [f"- {_row_id(e)} ({e['label']}): {e['remark']}" for e in es if e.get("remark")]
    if remarks:
        L += ["", "Remarks:", ""] + remarks
    if not d["complete"] and d.get("interrupted"):
        L += ["", f"**Interrupted** ({d['interrupted']}): the links not listed did not run."]
    elif not d["complete"]:                  # written after each link: the run is under way (or was killed)
        L += ["", "**Not finished**: the run is under way, or was stopped before it could say so; the links not "
                  "listed have not run yet."]
    return "\n".join(L) + "\n"


CSV_COLUMNS = ("row", "key", "label", "model", "chain", *SWITCHES, "variant", "cells", "outcome", "crater_radius",
               "crater_radius_final", "breakdown_time", "apex_velocity", "wall_time", "part_pp", "vs_reference_pp",
               "profile_max_diff_over_H", "profile_diff_at_breakdown_over_H", "error", "mesh")


def csv_text(d) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for e in d["links"]:
        vals = {"row": _row_id(e), **e, **e["switches"]}
        w.writerow(["" if vals.get(c) is None else (f"{vals[c]:.9g}" if isinstance(vals[c], float) else vals[c])
                    for c in CSV_COLUMNS])
    return buf.getvalue()


def figure(d, path):
    """R+ along the chain as a waterfall (each bar from the previous link's R+ to this one's,
    coloured by the sign of the part; the rows beside the chain as plain bars) and the dome
    profiles at the breakdown rise of every link."""
    from .figures import COLOURS, pyplot, save
    from .figures import legend as figs_legend
    plt = pyplot()
    es = d["links"]
    H = d["H"]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(13, 4.8), gridspec_kw={"width_ratios": [1.1, 1]})
    xs, names = [], []
    prev = None
    for i, e in enumerate(es):
        R = e["crater_radius"]
        ok = e["outcome"] in ANSWERED and R is not None
        x = i + (0.6 if not e["chain"] else 0.0)
        xs.append(x)
        names.append(f"{_row_id(e)} {e['label']}")
        if not ok:
            ax.text(x, 0.0, "failed", rotation=90, ha="center", va="bottom", fontsize=8, color="#d62728")
            prev = None if e["chain"] else prev
            continue
        top = R
        if e["chain"] and e["index"] > 0 and prev is not None and e["model"] == "fem2d":
            lo, hi = sorted((prev, R))
            ax.bar(x, max(hi - lo, 1e-12 * H), bottom=lo, color="#2ca02c" if R >= prev else "#d62728", width=0.7)
            top = hi
        else:
            col = COLOURS.get(e["model"], "#7f7f7f") if e["model"] != "fem2d" else "#7f7f7f"
            ax.bar(x, R, color=col, width=0.7, hatch="//" if not e["chain"] else None, edgecolor="white")
        if e["chain"] and e["index"] == 6 and prev is not None:
            ax.plot([x - 0.35, x + 0.35], [prev, prev], color="k", lw=0.8, ls=":")
        ax.text(x, top, f"{R:.3g}" + (f"\n{e['part_pp']:+.1f} pp" if e.get("part_pp") is not None else ""),
                ha="center", va="bottom", fontsize=7)
        if e["chain"]:
            if i + 1 < len(es) and es[i + 1]["chain"]:
                ax.plot([x + 0.35, x + 0.65], [R, R], color="k", lw=0.6)
            prev = R
    from matplotlib.patches import Patch
    ax.legend(handles=[Patch(color="#7f7f7f", label="fem2d R+"), Patch(color="#2ca02c", label="part > 0"),
                       Patch(color="#d62728", label="part < 0"), Patch(color=COLOURS["radial"], label="radial (paper)"),
                       Patch(facecolor="#7f7f7f", hatch="//", edgecolor="white", label="beside the chain")],
              fontsize=7, loc="lower left")
    ax.set_xticks(xs)
    ax.set_xticklabels(names, rotation=30, ha="right", fontsize=7)
    ax.set_ylabel("R+ [m]")
    sm = d["summary"]
    ax.set_title(f"R+ link by link (total gap {_pp(sm['total_gap_pp'])} pp)", fontsize=10)
    ax.grid(alpha=0.3, axis="y")
    cmap = plt.get_cmap("viridis")
    lab = d["breakdown_label"]
    n = max(1, len(es) - 1)
    xmax = 0.0
    for i, e in enumerate(es):
        for p in e["profiles"]:
            if p["label"] != lab:
                continue
            x, z = np.asarray(p["x"], float), np.asarray(p["z"], float)
            o = np.argsort(x)
            x, z = x[o], z[o]
            up = np.flatnonzero(z > 0.01 * max(float(np.max(z)), 1e-300))
            if up.size:
                xmax = max(xmax, float(x[up.max()]))
            style = dict(color=COLOURS[e["model"]], lw=1.6) if e["model"] != "fem2d" else dict(color=cmap(i / n))
            bx.plot(x / H, z / H, ls="--" if not e["chain"] else "-", label=f"{_row_id(e)} {e['label']}", **style)
    bx.set_xlim(0, max(1.3 * xmax / H, 1.0))
    bx.axhline(0.0, color="k", lw=0.8)
    bx.set_xlabel("distance from the axis x / H")
    bx.set_ylabel("surface height z / H")
    bx.set_title(f"dome at the breakdown rise ({lab})", fontsize=10)
    bx.grid(alpha=0.3)
    if bx.get_legend_handles_labels()[0]:
        figs_legend(bx, fontsize=7)
    fig.suptitle(f"{d['scene']}: the radial model's gap to fem2d, one assumption at a time", fontsize=10)
    return save(fig, path)


# -- the command -----------------------------------------------------------------------------

def _progress_line(*a):
    from radial._progress import line
    line(" ".join(str(x) for x in a))


def run_decompose(scene, out, resolution=DECOMPOSE_RESOLUTION, cells=200, force=False, echo=print,
                  progress=_progress_line, extras=True, mesh="conformal") -> dict:
    """The decomposition of a scene into the folder out (the policy of compare.outputs: new,
    empty or an earlier `compare decompose` output; force: or another compare command's).
    resolution: fem2d's preset, or a dict preset (n_up, n_down, growth; the tests' coarser
    mesh); extras: also the two rows beside the chain (the command always has them); mesh: the
    mesh lines of every fem2d link (fem2d.solve's mesh: "conformal", the default, or "rays", the
    rays from the charge: docs/validation.md, "The mesh lines across the rays"). Returns
    decompose.json's dict; its summary's status is "ok" or "undefined"."""
    from .outputs import InPlace, signals_held
    from .run import _have, code_version
    import os
    from fem2d.presets import MESH_METHODS
    if mesh not in MESH_METHODS:
        raise ValueError(f"compare decompose: mesh = {mesh!r}; it must be one of {', '.join(MESH_METHODS)}")
    check_switches(mesh)
    folder = InPlace(out, "decompose", force=force)            # refuses a folder that is not ours, before any work
    if "decompose.png" in folder.files:                          # no figure of an earlier run beside new numbers
        folder.remove("decompose.png")
    links = [lk for lk in chain(scene, cells) if extras or lk.chain]
    H = float(scene["charge.depth"])
    rises = profile_rises(scene)
    bl = rise_label(float(scene["model.breakdown_rise"]))
    d = {"scene": scene.name, "resolution": resolution if isinstance(resolution, str) else dict(resolution),
         "cells": cells, "mesh": mesh, "H": H, "breakdown_label": bl, "complete": False, "extras": bool(extras), "commit": commit(),
         "code_version": code_version(), "switch_defaults": dict(SWITCHES), "links": [], "summary": {}}
    entries = {}
    order = [i for i, lk in enumerate(links) if lk.model != "fem2d"] + \
            [i for i, lk in enumerate(links) if lk.model == "fem2d"]          # the radial rows first: milliseconds

    def save(final=False):
        d["links"] = [entries[i] for i in sorted(entries)]
        d["summary"] = decomposition(d["links"], H, bl)
        folder.write_json("decompose.json", {**d, "resolved_scene": scene.to_dict()})
        folder.write_text("decompose.csv", csv_text(d))
        folder.write_text("decompose.md", table(d) + (("\n![R+ link by link and the dome profiles](decompose.png)\n")
                                                      if final and _have("matplotlib") else ""))

    try:
        for n, i in enumerate(order, 1):
            lk = links[i]
            what = ("fem2d " + (", ".join(f"{k}={v}" for k, v in lk.switches.items() if v != SWITCHES[k])
                                or "defaults") if lk.model == "fem2d" else MODEL_LABELS[lk.model])
            progress(f"decompose {scene.name} [{n}/{len(links)}] {_row_id({'index': i, 'chain': lk.chain})}. "
                     f"{lk.label}: {what} ...")
            try:
                res, wall = _solve(lk, scene, resolution, rises, mesh)
                e = _record(lk, i, res, wall, mesh=mesh)
            except KeyboardInterrupt as ki:
                import fem2d
                if isinstance(ki, fem2d.Interrupted):
                    entries[i] = _record(lk, i, ki.result, ki.result.wall_time, mesh=mesh)
                raise
            except Exception as ex:                       # the solver raised: a failed link, said and kept
                if _signals.is_interrupt(ex):             # ... unless a Ctrl-C / SIGTERM caused it (radial._signals)
                    raise KeyboardInterrupt from ex
                if os.environ.get("COMPARE_DEBUG"):
                    raise
                e = _record(lk, i, error=f"{type(ex).__name__}: {ex}", mesh=mesh)
            entries[i] = e
            progress(f"decompose {scene.name} [{n}/{len(links)}] {_row_id(e)}. {lk.label}: {e['outcome']}, "
                     f"R+ {_f(e['crater_radius'])} m, breakdown {_f(e['breakdown_time'])} s, "
                     f"{_f(e['wall_time'], '.3g')} s" + (f" ({e['error']})" if e.get("error") else ""))
            save()
    except KeyboardInterrupt:
        with signals_held():
            d["interrupted"] = f"after {sum(1 for e in entries.values() if e['outcome'] != 'interrupted')} of " \
                               f"{len(links)} links"
            save()
            print(f"{folder.shown}: interrupted; the finished links are kept in decompose.json, decompose.md and "
                  "decompose.csv (\"complete\": false)", file=sys.stderr)
        raise
    d["complete"] = True
    save()
    if _have("matplotlib"):
        figure(d, folder / "decompose.png")
        folder.register("decompose.png")
        save(final=True)
    else:
        echo("note: the figure decompose.png is not drawn: matplotlib is not installed (pip install '.[viz]')")
    echo(table(d))
    sm = d["summary"]
    written = ["decompose.md", "decompose.json", "decompose.csv"] + (["decompose.png"] if _have("matplotlib") else [])
    echo(f"wrote {folder.shown}/: {', '.join(written)}")
    if sm["status"] != "ok":
        print(f"compare decompose {scene.name}: the decomposition is not complete: " + "; ".join(sm["undefined"]),
              file=sys.stderr)
    return d
