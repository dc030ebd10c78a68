"""Write docs/scene-format.md from the scene schema (radial/scene.py), so the page and the
loader cannot disagree.   python scripts/make_scene_doc.py"""
from pathlib import Path

from radial.scene import FREE_TABLES, SCHEMA, SECTIONS

HEAD = """# Scene format

A scene is a TOML file (read with the standard library's `tomllib`). The scenes shipped in
`radial/scenes/` are found by name (`compare list` shows them); anything else is a path.
SI units everywhere, angles in degrees. This page is written from the schema in
`radial/scene.py` by `python scripts/make_scene_doc.py`; a test checks that it lists every key.

Loading checks every value: its type (a number, or a string), that it is finite, its range,
and the combinations below. Unknown keys and tables are errors (the nearest valid key is
suggested). Every message names the file, the key, the value and what is allowed.

Combinations checked:
- `charge.cavity_radius` < `charge.depth`, and `charge.charge_radius` < `charge.depth`;
- either `charge.cavity_pressure` is given (then `charge.gas_fraction` is 0), or
  `charge.energy` > 0 and `charge.gas_fraction` > 0 give p1 = 3 (gamma - 1) beta E / (4 pi r1^3);
- `charge.kinetic_fraction` > 0 needs `charge.energy` > 0; alpha + beta <= 1.

`[source]` maps dotted keys (and `scene`) to strings saying where each number comes from:
a publication, a calibration (and against what), or an assumption. Every number in a shipped
scene has one (a test checks it).

| key | unit | default | allowed | meaning |
|---|---|---|---|---|
"""


def main():
    rows = []
    for k in SCHEMA:
        default = "required" if (k.default is None and not k.optional) else (
            "none" if k.default is None else (repr(k.default) if k.kind == "str" else f"{k.default:g}"))
        rows.append(f"| `{k.dotted}` | {k.unit or '-'} | {default} | {k.allowed()} | {k.doc} |")
    text = HEAD + "\n".join(rows) + "\n\nTables: " + ", ".join(f"`[{s}]`" for s in SECTIONS + FREE_TABLES) + ".\n"
    out = Path(__file__).resolve().parents[1] / "docs" / "scene-format.md"
    out.write_text(text)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
