"""report.md: the tables of metrics.json and the figures, for one scene."""
from __future__ import annotations

__all__ = ["render", "fmt", "pct", "RESULT_COLUMNS", "COMPARISON_ROWS", "RESULT_ROWS", "consistent_rows"]


def fmt(x, digits=4):
    """The one way a number is written in the report (tests compare it with metrics.json)."""
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    return f"{x:.{digits}g}"


def pct(x):
    return "-" if x is None else f"{100 * x:+.2f}%"


# the comparison table: (label, key in metrics["comparison"], "pct" or "num")
COMPARISON_ROWS = (
    ("R+: radial vs fem2d", "crater_radius_rel_diff", "pct"),
    ("final radius: radial vs fem2d", "crater_radius_final_rel_diff", "pct"),
    ("final radius: radial vs observed", "radial_vs_observed_rel_diff", "pct"),
    ("final radius: fem2d vs observed", "fem2d_vs_observed_rel_diff", "pct"),
    ("breakdown time: radial vs fem2d", "breakdown_time_rel_diff", "pct"),
    ("apex velocity at breakdown: radial vs fem2d", "apex_velocity_rel_diff", "pct"),
    ("apex velocity history, relative L2", "apex_velocity_history_rel_l2", "num"),
    ("apex rise history, relative L2", "apex_rise_history_rel_l2", "num"),
    ("dome profile, largest max difference / H (H/6, H/3, H/2)", "dome_profile_max_diff_over_H", "num"),
    ("dome profile, largest RMS difference / H", "dome_profile_rms_diff_over_H", "num"),
    ("ejected mass: radial vs fem2d", "ejected_mass_rel_diff", "pct"),
    ("heap thickness over R to 3 R, relative L2 (radial vs fem2d)", "heap_rel_l2", "num"),
    ("heap at 2 R_observed: empirical 0.9 D (1/2)^3.86 [m]", "empirical_heap_at_2R", "num"),
    ("heap at 2 R_observed: radial [m]", "radial_heap_at_2R", "num"),
    ("heap at 2 R_observed: fem2d [m]", "fem2d_heap_at_2R", "num"),
    ("speed-up (fem2d wall time / radial wall time)", "speedup", "num"),
    ("Glasstone Fig. 6.72 radius [m]", "glasstone_radius", "num"),
    ("crater depth: radial vs observed (apparent)", "radial_depth_vs_observed_rel_diff", "pct"),
    ("crater depth: fem2d vs observed (apparent)", "fem2d_depth_vs_observed_rel_diff", "pct"),
    ("Glasstone Fig. 6.72b apparent depth [m]", "glasstone_depth", "num"),
)
# the results table: (label, key in each model's metrics, key in metrics["observed"] or None)
RESULT_ROWS = (("outcome", "outcome", None), ("R+ (intermediate crater radius) [m]", "crater_radius", "crater_radius"),
               ("final crater radius [m]", "crater_radius_final", "crater_radius"),
               ("breakdown time [s]", "breakdown_time", "breakdown_time"),
               ("apex velocity at breakdown [m/s]", "apex_velocity", None),
               ("crater depth (cone; no fallback) [m]", "crater_depth", "crater_depth"),
               ("crater volume (cone) [m^3]", "crater_volume", None),
               ("lip height (highest heap within R to 2 R) [m]", "lip_height", None),
               ("wall time [s]", "wall_time", None))


# the columns of the results table: the models' blocks in metrics.json, then the observations
RESULT_COLUMNS = ("radial (paper)", "radial (consistent)", "fem2d", "observed")
RESULT_HEADER = "| | " + " | ".join(RESULT_COLUMNS) + " |"


def consistent_rows():
    """COMPARISON_ROWS for metrics["comparison_consistent"]: the same quantities with the
    consistent variant in place of the paper's (radial_* keys as radial_consistent_*); the rows
    of no radial model (fem2d against the observed crater, Glasstone) stay in the first table."""
    out = []
    for label, key, kind in COMPARISON_ROWS:
        if key.startswith("fem2d_") or key.startswith("empirical") or key.startswith("glasstone_"):
            continue
        out.append((label.replace("radial", "radial (consistent)"),
                    key.replace("radial_", "radial_consistent_", 1) if key.startswith("radial_") else key, kind))
    return tuple(out)


def _comparison(L, c, rows, title, other):
    L += ["", title, "", "| quantity | value |", "|---|---|"]
    for label, key, kind in rows:
        if key in c:
            L.append(f"| {label} | {pct(c[key]) if kind == 'pct' else fmt(c[key])} |")
    prof = c.get("profiles", {})
    if prof:
        L += ["", "Dome profiles at equal apex rise and at equal times (difference of the surface "
                  "height over the dome, divided by H):", "",
              f"| matched at | max / H | RMS / H | t {other} [s] | t fem2d [s] |", "|---|---|---|---|---|"]
        for lab, d in prof.items():
            L.append(f"| {lab} | {fmt(d['max_over_H'])} | {fmt(d['rms_over_H'])} | {fmt(d['time_radial'])} | "
                     f"{fmt(d['time_fem2d'])} |")


def render(metrics, figures, notes):
    """metrics: the metrics.json dict; figures: {key: (file, caption)}; notes: lines."""
    m = metrics
    sc = m["resolved_scene"]
    H = sc["charge"]["depth"]
    L = [f"# {m['scene']}: radial model and finite-element reference", "",
         f"{sc.get('title', '')}", "",
         f"Depth of burial H = {fmt(H)} m; cavity radius r1 = {fmt(sc['charge']['cavity_radius'])} m. "
         f"Code version {m['code_version']['ejecta']} (numpy {m['code_version']['numpy']}, "
         f"numba {m['code_version']['numba']}); the resolved scene is `scene.toml` beside this file.", ""]
    L += ["## Results", "", RESULT_HEADER, "|---|---|---|---|---|"]
    r, rc, f = m.get("radial", {}), m.get("radial_consistent", {}), m.get("fem2d", {})
    obs = m.get("observed", {})
    for label, key, okey in RESULT_ROWS:
        L.append(f"| {label} | {fmt(r.get(key))} | {fmt(rc.get(key))} | {fmt(f.get(key))} | "
                 f"{fmt(obs.get(okey)) if okey else '-'} |")
    L.append(f"| resolution | {r.get('cells', '-')} cells | {rc.get('cells', '-')} cells | "
             f"{f.get('resolution', '-')} ({f.get('dofs', '-')} DOFs) | |")
    if f:
        L += ["", f"fem2d run: {f.get('steps')} steps, {f.get('remeshes')} remeshes, volume drift "
                  f"{fmt(f.get('volume_drift'), 2)}, energy budget closed to {fmt(f.get('energy_error'), 2)}."]
    if m.get("comparison"):
        _comparison(L, m["comparison"], COMPARISON_ROWS, "## Comparison", "radial")
    if m.get("comparison_consistent"):
        _comparison(L, m["comparison_consistent"], consistent_rows(),
                    "## Comparison: the consistent variant", "radial (consistent)")
    if figures:
        L += ["", "## Figures", ""]
        for key, (name, caption) in figures.items():
            L += [f"![{caption}]({name})", "", f"*{caption}*", ""]
    if notes:
        L += ["", "## Notes", ""] + [f"- {n}" for n in notes]
    L += provenance_lines(m)
    return "\n".join(L) + "\n"


def provenance_lines(m):
    """The report's account of what ran: commit or version, dependencies, CPU, command line,
    every numerical option (metrics.json's "provenance" and "options")."""
    pv, opts = m.get("provenance"), m.get("options")
    if not pv:
        return []
    src = (f"commit {pv['commit']}" + (" (with uncommitted changes)" if pv.get("dirty") else "")) if pv.get("commit") \
        else f"version {pv['version']} (not a git checkout)"
    L = ["## Provenance", "", f"- Code: ejecta {src}; Python {pv['python']}.",
         "- Dependencies: " + ", ".join(f"{k} {v}" for k, v in pv["versions"].items() if k != "ejecta") + ".",
         f"- CPU: {pv['cpu'].get('model')} ({pv['cpu'].get('machine')}), {pv['cpu'].get('usable')} of "
         f"{pv['cpu'].get('cores')} cores usable; {pv['platform']}.",
         "- Command: `" + " ".join(pv["command"]) + "`."]
    for model, o in (opts or {}).items():
        L.append(f"- Options of {model}: " + ", ".join(f"{k} = {v}" for k, v in o.items()) + ".")
    return L + [""]
