"""The package's layers, checked on the source: no import circles among trackopt's modules and no
module importing from a layer above its own, counting the imports inside functions (the lazy
ones) as well as those at the top of a module.

Layers, bottom up: constants and the validators; models, parameters, presets; terrain; the
problem; plots (they import nothing above the problem, and read results, maps and problems by
their attributes); limits, results and file schemas (io); traversability and simulation;
solvers; planners; the seeded solve (pipeline); studies; the ``trackopt`` facade; the CLI.
A module may import its own layer or any below; the facade reaches the rest by name only.
"""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent / "trackopt"

LAYERS = (
    ("trackopt.constants", "trackopt._sym", "trackopt._validate", "trackopt.progress",
     "trackopt._format"),
    ("trackopt.models", "trackopt.params", "trackopt.presets"),
    ("trackopt.terrain", "trackopt.georef", "trackopt.paths"),
    ("trackopt.problem",),
    ("trackopt.plots",),
    ("trackopt.limits", "trackopt.result", "trackopt.io"),
    ("trackopt.traversability", "trackopt.simulation"),
    ("trackopt.solvers",),
    ("trackopt.planners",),
    ("trackopt.pipeline",),
    ("trackopt.studies",),
    ("trackopt",),
    ("trackopt.cli", "trackopt.__main__"),
)


def _modules() -> dict:
    out = {}
    for f in ROOT.rglob("*.py"):
        parts = f.relative_to(ROOT.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = f
    return out


def _imports(mods) -> dict:
    """module -> the trackopt modules it imports (module level and inside functions)."""
    edges = {}
    for m, f in mods.items():
        pkg = m if f.name == "__init__.py" else m.rsplit(".", 1)[0]
        found = set()
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = pkg
                for _ in range(max(node.level - 1, 0)):
                    base = base.rsplit(".", 1)[0]
                mod = node.module if not node.level else (f"{base}.{node.module}" if node.module else base)
                targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in mods else mod for a in node.names]
            else:
                continue
            found |= {t for t in targets if t in mods and t != m}
        edges[m] = found
    return edges


def _rank(module: str) -> int:
    best = (-1, -1)
    for i, names in enumerate(LAYERS):
        for n in names:
            if (module == n or module.startswith(n + ".")) and len(n) > best[1]:
                best = (i, len(n))
    assert best[0] >= 0, f"{module} is in no layer: add it to LAYERS"
    return best[0]


def _cycles(edges) -> list:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, comps = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(sorted(comp))

    for v in edges:
        if v not in index:
            visit(v)
    return comps


def test_no_import_circles():
    assert _cycles(_imports(_modules())) == []


def test_no_module_imports_from_a_higher_layer():
    edges = _imports(_modules())
    upward = sorted((m, t) for m, ts in edges.items() for t in ts if _rank(t) > _rank(m))
    assert upward == []


def test_only_the_top_imports_by_name():
    """``importlib.import_module`` hides an import from this check (the solvers once reached up to
    the planners that way); only the package facade's lazy names and the CLI's subcommands (the
    top two layers) use it."""
    users = sorted(str(f.relative_to(ROOT)) for f in ROOT.rglob("*.py")
                   if "import_module(" in f.read_text())
    assert users == ["__init__.py", "cli/__init__.py"]
