"""The package's layering: data flows one way, no import cycles, imports at the top of modules.

The layers, lowest first (docs/architecture.md); a module may import from its own layer
and from the layers below it, never from above.
"""

from __future__ import annotations

import ast
import pathlib

import grimp
import pytest

LAYERS = (
    "planner.errors",
    "planner.model",
    "planner.world",
    "planner.collision",
    "planner.kinematics",
    "planner.constraints",
    "planner.planning",
    "planner.trajectory",
    "planner.io",
    "planner.bench",
    "planner.viz",
    "planner.cli",
)
PACKAGE = pathlib.Path(__file__).resolve().parent.parent / "planner"
# Imports deferred on purpose: heavy optional dependencies, loaded only when asked for; the
# sphere-cover generator (trimesh and scipy: most of a second), needed on a cache miss; scipy
# (distance grids of occupancy maps); the viewer (meshcat, IPython, tornado: half a second),
# needed by `planner plan` only for --html or --velocity-plot; pypcd4 (half a second), only
# for .pcd clouds. A module and its submodules.
DEFERRED = {"ray", "matplotlib", "planner.collision.sphere_cover", "scipy", "planner.viz", "pypcd4"}


def _deferred(name: str) -> bool:
    return any(name == d or name.startswith(d + ".") for d in DEFERRED)


@pytest.fixture(scope="module")
def graph() -> grimp.ImportGraph:
    return grimp.build_graph("planner", include_external_packages=False)


@pytest.mark.parametrize("lower", LAYERS[:-1])
def test_no_layer_imports_a_layer_above_it(graph, lower):
    for higher in LAYERS[LAYERS.index(lower) + 1 :]:
        chain = graph.find_shortest_chain(importer=lower, imported=higher, as_packages=True)
        assert chain is None, f"{lower} reaches up to {higher}: {' -> '.join(chain)}"


def test_no_import_cycles(graph):
    cycles = []
    for module in sorted(graph.modules):
        for imported in graph.find_modules_directly_imported_by(module):
            if graph.find_shortest_chain(importer=imported, imported=module) is not None:
                cycles.append((module, imported))
    assert not cycles, f"import cycles: {cycles[:5]}"


def _local_imports(path: pathlib.Path) -> list[str]:
    """`module:line` of every import inside a function or method of `path`."""
    tree = ast.parse(path.read_text(), str(path))
    found = []
    for fn in ast.walk(tree):
        if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        for node in ast.walk(fn):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            else:
                continue
            if not all(_deferred(n) for n in names):
                found.append(f"{path.relative_to(PACKAGE.parent)}:{node.lineno} {', '.join(names)}")
    return found


def test_imports_are_at_the_top_of_modules():
    found = [hit for p in sorted(PACKAGE.rglob("*.py")) for hit in _local_imports(p)]
    assert not found, "function-local imports:\n" + "\n".join(found)


def test_bench_and_viz_do_not_import_each_other(graph):
    for a, b in (("planner.bench", "planner.viz"), ("planner.viz", "planner.bench")):
        chain = graph.find_shortest_chain(importer=a, imported=b, as_packages=True)
        assert chain is None, f"{a} reaches {b}: {' -> '.join(chain)}"
