"""Scenes: TOML files describing one ejection explosion (charge, medium, ambient, model).

A scene is read with the standard library's ``tomllib`` and checked against ``SCHEMA``:
every key has a type, a unit, an allowed range and a default (or is required). Unknown
keys, wrong types, non-finite numbers, values out of range and inconsistent combinations
raise :class:`SceneError`, whose message names the file, the key, the value and what is
allowed. Shipped scenes live in ``radial/scenes/`` and are found by name.

SI units everywhere; angles in degrees.
"""
from __future__ import annotations

import dataclasses
import difflib
import math
import re
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

__all__ = ["Scene", "SceneError", "load_scene", "scene_from_dict", "scene_names", "SCHEMA", "shipped_scene_path"]


class SceneError(ValueError):
    """A scene file or value that cannot be used; the message says where and why."""


@dataclasses.dataclass(frozen=True)
class Key:
    """One scene key: where it lives, its type, unit, range and meaning."""

    section: str
    name: str
    kind: str                      # "float" | "str"
    unit: str
    doc: str
    default: Any = None            # None: required (unless `optional`)
    optional: bool = False         # may be absent with no default (value None)
    low: float | None = None
    high: float | None = None
    low_open: bool = False         # True: value must be > low (else >= low)
    high_open: bool = False        # True: value must be < high (else <= high)
    choices: tuple = ()            # for strings: the allowed values (empty: any)

    @property
    def dotted(self) -> str:
        return f"{self.section}.{self.name}" if self.section else self.name

    def allowed(self) -> str:
        if self.kind == "str":
            return ("one of " + ", ".join(repr(c) for c in self.choices)) if self.choices else "a string"
        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.low_open else '>='} {self.low:g}")
        if self.high is not None:
            parts.append(f"{'<' if self.high_open else '<='} {self.high:g}")
        rng = " and ".join(parts)
        return "a finite number" + (f" {rng}" if rng else "")


_F = "float"
SCHEMA: tuple[Key, ...] = (
    Key("", "name", "str", "", "short name of the scene (used for output folders)"),
    Key("", "title", "str", "", "one-line description", default=""),
    # -- charge ------------------------------------------------------------------------
    Key("charge", "depth", _F, "m", "H, depth of the charge centre below the ground surface",
        low=0.0, low_open=True),
    Key("charge", "cavity_radius", _F, "m", "r1 at the start of the dome stage",
        low=0.0, low_open=True),
    Key("charge", "charge_radius", _F, "m", "R in the initial ray mass m0 (defaults to cavity_radius)",
        optional=True, low=0.0, low_open=True),
    Key("charge", "cavity_pressure", _F, "Pa",
        "p1 at the start; if absent, p1 = 3 (gamma - 1) beta E / (4 pi r1^3) (section 4)",
        optional=True, low=0.0, low_open=True),
    Key("charge", "energy", _F, "J", "E, explosion energy", default=0.0, low=0.0),
    Key("charge", "kinetic_fraction", _F, "1", "alpha, kinetic energy of the medium / E at the start",
        default=0.0, low=0.0, high=1.0),
    Key("charge", "gas_fraction", _F, "1", "beta, internal energy of the cavity gas / E at the start",
        default=0.0, low=0.0, high=1.0),
    Key("charge", "gamma", _F, "1", "adiabatic index of the cavity gas", default=1.4,
        low=1.0, low_open=True, high=3.0),
    # -- medium ------------------------------------------------------------------------
    Key("medium", "density", _F, "kg/m^3", "rho, density of the medium", low=0.0, low_open=True),
    Key("medium", "shear_modulus", _F, "Pa", "mu, shear modulus", low=0.0, low_open=True),
    Key("medium", "cohesion", _F, "Pa", "c, cohesion in tau* = c + k p", default=0.0, low=0.0),
    Key("medium", "friction", _F, "1", "k, friction coefficient in tau* = c + k p", low=0.0, high=10.0),
    Key("medium", "heap_density", _F, "kg/m^3", "rho1, bulk density of the ejecta heap (defaults to density)",
        optional=True, low=0.0, low_open=True),
    Key("medium", "glasstone_curve", "str", "", "which empirical crater curve of Glasstone & Dolan Fig. 6.72 "
        "applies (for the report)", optional=True, choices=("dry soil", "dry hard rock", "wet soil")),
    # -- ambient -----------------------------------------------------------------------
    Key("ambient", "pressure", _F, "Pa", "p2, pressure above the ground surface", default=101325.0, low=0.0),
    Key("ambient", "gravity", _F, "m/s^2", "g, acceleration of gravity", default=9.81, low=0.0),
    # -- model -------------------------------------------------------------------------
    Key("model", "theta_max_deg", _F, "deg", "theta0, edge of the moving region of the radial model",
        default=85.0, low=0.0, low_open=True, high=90.0, high_open=True),
    Key("model", "breakdown_rise", _F, "1", "the dome stage ends when the axis has risen by this fraction of H",
        default=0.5, low=0.0, low_open=True, high=2.0),
    Key("model", "variant", "str", "", "which radial model: the paper's equations, or the energy-consistent "
        "variant of docs/theory.md", default="paper", choices=("paper", "consistent")),
    Key("model", "max_time", _F, "s",
        "guard on the dome stage's duration (default: 40 x the larger of H sqrt(rho / p1) and sqrt(H / g))",
        optional=True, low=0.0, low_open=True),
    # -- observed (optional measured values) ---------------------------------------------
    Key("observed", "crater_radius", _F, "m", "measured crater radius (compared with R+)",
        optional=True, low=0.0),
    Key("observed", "crater_depth", _F, "m", "measured crater depth", optional=True, low=0.0),
    Key("observed", "breakdown_time", _F, "s", "measured time of dome breakdown (venting)",
        optional=True, low=0.0),
    Key("observed", "dome_rise_at_breakdown", _F, "m", "measured dome rise when it vented",
        optional=True, low=0.0),
)

_BY_DOTTED = {k.dotted: k for k in SCHEMA}
# a scene's name names its output folder: a plain file name, never '.', '..' or a path
_PLAIN_NAME = re.compile(r"[^\W][\w.+-]{0,99}")
SECTIONS = ("charge", "medium", "ambient", "model", "observed")
# free-form tables: [source] maps dotted keys (or "scene") to provenance strings
FREE_TABLES = ("source",)


@dataclasses.dataclass(frozen=True)
class Scene:
    """A validated scene. ``values`` maps dotted keys to resolved values (defaults filled)."""

    values: dict
    path: str = "<memory>"
    source: dict = dataclasses.field(default_factory=dict)

    def __getitem__(self, dotted: str):
        return self.values[dotted]

    @property
    def name(self) -> str:
        return self.values["name"]

    @property
    def title(self) -> str:
        return self.values["title"]

    def replace(self, **changes) -> "Scene":
        """A new validated scene with dotted keys changed: ``scene.replace(**{"medium.friction": 0.5})``."""
        raw = self.to_dict()
        for dotted, value in changes.items():
            if dotted not in _BY_DOTTED:
                raise SceneError(_unknown_key_message(self.path, dotted))
            sec, _, key = dotted.rpartition(".")
            (raw.setdefault(sec, {}) if sec else raw)[key] = value
        return _validate(raw, self.path + " (modified)")

    def to_dict(self) -> dict:
        """Nested dict in the TOML layout, resolved values only (None left out)."""
        out: dict = {}
        for k in SCHEMA:
            v = self.values.get(k.dotted)
            if v is None:
                continue
            (out.setdefault(k.section, {}) if k.section else out)[k.name] = v
        if self.source:
            out["source"] = dict(self.source)
        return out

    def to_toml(self) -> str:
        """The resolved scene as TOML text (reads back to the same scene: tomli-w escapes every
        string, newlines and quotes included)."""
        import tomli_w
        d = self.to_dict()
        ordered = {"name": d["name"], "title": d.get("title", "")}
        for sec in SECTIONS + FREE_TABLES:
            if sec in d:
                ordered[sec] = {k: (float(v) if isinstance(v, (int, float)) and not isinstance(v, str) else v)
                                for k, v in d[sec].items()}
        return tomli_w.dumps(ordered)


def shipped_scene_path(name: str) -> Path | None:
    p = resources.files("radial.scenes") / f"{name}.toml"
    return Path(str(p)) if p.is_file() else None


def scene_names() -> list[str]:
    """Names of the shipped scenes, sorted."""
    d = resources.files("radial.scenes")
    return sorted(p.name[:-5] for p in d.iterdir() if p.name.endswith(".toml"))


def load_scene(name_or_path) -> Scene:
    """Load and validate a scene: a shipped scene's name (``"schooner"``) or a path to a TOML file."""
    if isinstance(name_or_path, Scene):
        return name_or_path
    s = str(name_or_path)
    path = shipped_scene_path(s) if "/" not in s and not s.endswith(".toml") else None
    if path is None:
        path = Path(s)
        if not path.exists():
            names = scene_names()
            close = difflib.get_close_matches(s, names, n=3, cutoff=0.5)
            hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
            raise SceneError(f"{s}: no shipped scene of that name and no such file.{hint} "
                             f"Shipped scenes: {', '.join(names)}.")
    try:
        text = path.read_bytes()
    except OSError as e:
        raise SceneError(f"{path}: cannot read the scene file ({e.strerror or e}).") from None
    try:
        raw = tomllib.loads(text.decode("utf-8"))
    except UnicodeDecodeError:
        raise SceneError(f"{path}: not a text (UTF-8) file, so not a TOML scene.") from None
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"{path}: not valid TOML: {e}.") from None
    return _validate(raw, str(path))


def _unknown_key_message(path: str, dotted: str) -> str:
    close = difflib.get_close_matches(dotted, list(_BY_DOTTED), n=1, cutoff=0.6)
    if not close:  # try the bare key name against every key name
        tail = dotted.rpartition(".")[2]
        close = [k.dotted for k in SCHEMA if k.name == tail] or \
            [k.dotted for k in SCHEMA if k.name in difflib.get_close_matches(tail, [q.name for q in SCHEMA], n=1)]
    hint = f" Did you mean '{close[0]}'?" if close else ""
    return f"{path}: unknown key '{dotted}'.{hint} Allowed keys are listed in docs/scene-format.md."


def scene_from_dict(raw: dict, path: str = "<memory>") -> Scene:
    """A validated Scene from the nested dict of a scene file (as tomllib reads it, or as
    Scene.to_dict gives it); path names it in messages. Raises SceneError."""
    return _validate(raw, path)


def _validate(raw: dict, path: str) -> Scene:
    if not isinstance(raw, dict):
        raise SceneError(f"{path}: a scene must be a TOML table.")
    values: dict = {}
    flat: dict = {}
    for top, v in raw.items():
        if top in SECTIONS:
            if not isinstance(v, dict):
                raise SceneError(f"{path}: '{top}' must be a table ([{top}]), got {v!r}.")
            for k, vv in v.items():
                if isinstance(vv, dict):
                    raise SceneError(_unknown_key_message(path, f"{top}.{k}"))
                flat[f"{top}.{k}"] = vv
        elif top in FREE_TABLES:
            if not isinstance(v, dict):
                raise SceneError(f"{path}: '{top}' must be a table ([{top}]), got {v!r}.")
        elif isinstance(v, dict):
            raise SceneError(f"{path}: unknown table [{top}]. Allowed tables: "
                             f"{', '.join('[' + s + ']' for s in SECTIONS + FREE_TABLES)}.")
        else:
            flat[top] = v
    for dotted in flat:
        if dotted not in _BY_DOTTED:
            raise SceneError(_unknown_key_message(path, dotted))
    for key in SCHEMA:
        d = key.dotted
        if d not in flat:
            if key.default is None and not key.optional:
                raise SceneError(f"{path}: missing key '{d}' [{key.unit or '-'}] ({key.doc}); "
                                 f"it must be {key.allowed()}.")
            values[d] = key.default
            continue
        values[d] = _check_value(path, key, flat[d])
    source = raw.get("source", {})
    for k, v in source.items():
        if not isinstance(v, str):
            raise SceneError(f"{path}: [source] entry '{k}' must be a string saying where the number "
                             f"comes from, got {v!r}.")
        if k != "scene" and k not in _BY_DOTTED:
            raise SceneError(f"{path}: [source] names an unknown key '{k}'. " +
                             _unknown_key_message(path, k).split(": ", 1)[1])
    _check_consistency(path, values)
    return Scene(values=values, path=path, source=dict(source))


def _check_value(path: str, key: Key, v):
    d = key.dotted
    if key.kind == "str":
        if not isinstance(v, str):
            raise SceneError(f"{path}: key '{d}' = {v!r} has the wrong type; it must be {key.allowed()}.")
        if key.choices and v not in key.choices:
            close = difflib.get_close_matches(v, key.choices, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise SceneError(f"{path}: key '{d}' = {v!r}{hint}: it must be {key.allowed()}.")
        if key.name == "name" and not _PLAIN_NAME.fullmatch(v):
            raise SceneError(f"{path}: key 'name' = {v!r}: it must be a plain file name (it names the output "
                             "folder): 1 to 100 letters, digits, '_', '-', '+' or '.', not starting with '.' or '-'.")
        return v
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise SceneError(f"{path}: key '{d}' = {v!r} has the wrong type; it must be {key.allowed()}"
                         f" [{key.unit}].")
    try:
        x = float(v)
    except OverflowError:                  # an integer of hundreds of digits
        raise SceneError(f"{path}: key '{d}' = {str(v)[:8]}... (an integer of {len(str(abs(v)))} digits) is too "
                         f"large; it must be {key.allowed()} [{key.unit}].") from None
    if not math.isfinite(x):
        raise SceneError(f"{path}: key '{d}' = {v!r} is not finite; it must be {key.allowed()} [{key.unit}].")
    bad = False
    if key.low is not None:
        bad |= x <= key.low if key.low_open else x < key.low
    if key.high is not None:
        bad |= x >= key.high if key.high_open else x > key.high
    if bad:
        raise SceneError(f"{path}: key '{d}' = {v!r} is out of range; it must be {key.allowed()} [{key.unit}].")
    return x


def _check_consistency(path: str, v: dict) -> None:
    H, r1 = v["charge.depth"], v["charge.cavity_radius"]
    if not H > r1:
        raise SceneError(f"{path}: key 'charge.cavity_radius' = {r1:g} m must be smaller than "
                         f"'charge.depth' = {H:g} m (the cavity must lie below the ground surface).")
    if v["charge.charge_radius"] is None:
        v["charge.charge_radius"] = r1
    if not v["charge.charge_radius"] < H:
        raise SceneError(f"{path}: key 'charge.charge_radius' = {v['charge.charge_radius']:g} m must be "
                         f"smaller than 'charge.depth' = {H:g} m.")
    if v["medium.heap_density"] is None:
        v["medium.heap_density"] = v["medium.density"]
    E, beta, alpha = v["charge.energy"], v["charge.gas_fraction"], v["charge.kinetic_fraction"]
    if v["charge.cavity_pressure"] is None:
        if not (E > 0 and beta > 0):
            raise SceneError(f"{path}: key 'charge.cavity_pressure' is missing; give it [Pa], or give "
                             f"'charge.energy' > 0 and 'charge.gas_fraction' > 0 (now {E:g} J and {beta:g}).")
    elif beta > 0:
        raise SceneError(f"{path}: key 'charge.gas_fraction' = {beta:g} conflicts with 'charge.cavity_pressure'"
                         f" = {v['charge.cavity_pressure']:g} Pa; give only one of them (gas_fraction = 0 "
                         "when cavity_pressure is given).")
    if alpha > 0 and not E > 0:
        raise SceneError(f"{path}: key 'charge.kinetic_fraction' = {alpha:g} needs 'charge.energy' > 0 "
                         f"(now {E:g} J).")
    if alpha + beta > 1.0:
        raise SceneError(f"{path}: keys 'charge.kinetic_fraction' + 'charge.gas_fraction' = {alpha + beta:g}; "
                         "their sum must be <= 1 (fractions of the same energy E).")
