"""The layers point one way: compare -> fem2d -> radial. radial imports nothing of fem2d or
compare, fem2d nothing of compare, and the modules of compare import each other without a
cycle. Read from the source (every import statement, at the top or inside a function), so a
lazy import that breaks the rule fails here too."""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def imports(package):
    """{module: set of imported top-level module paths} for every .py file of package."""
    out = {}
    for f in sorted((ROOT / package).rglob("*.py")):
        mod = ".".join(f.relative_to(ROOT).with_suffix("").parts)
        if mod.endswith(".__init__"):
            mod = mod[: -len(".__init__")]
        names = set()
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom):
                if node.level:                       # relative: resolve against the module's package
                    base = mod.split(".") if f.name == "__init__.py" else mod.split(".")[:-1]
                    base = base[: len(base) - (node.level - 1)]
                    target = ".".join(base + ([node.module] if node.module else []))
                    names.add(target)
                    if not node.module:
                        names |= {f"{target}.{a.name}" for a in node.names}
                else:
                    names.add(node.module)
        out[mod] = names
    return out


@pytest.mark.parametrize("package,forbidden", [("radial", ("fem2d", "compare")), ("fem2d", ("compare",))])
def test_lower_layers_import_nothing_of_the_upper(package, forbidden):
    bad = [(m, n) for m, names in imports(package).items() for n in names
           if n.split(".")[0] in forbidden]
    assert not bad, bad


def test_compare_has_no_import_cycle():
    mods = imports("compare")
    graph = {m: {n for n in names if n in mods and n != m} for m, names in mods.items()}
    graph = {m: {n for n in deps if n != "compare"} for m, deps in graph.items()}   # the package's own __init__
    state, cycle = {}, []

    def visit(m, path):
        state[m] = 1
        for n in graph[m]:
            if state.get(n) == 1:
                cycle.append(path[path.index(n):] + [n])
            elif n not in state:
                visit(n, path + [n])
        state[m] = 2
    for m in graph:
        if m not in state:
            visit(m, [m])
    assert not cycle, cycle
