"""The project's import graph: no circle anywhere, and inside ``grounding`` every arrow points down.

``../shared/tools/check_layers.py`` checks the six packages' layering; this checks the modules:
every import a module makes (at the top, under ``TYPE_CHECKING`` or inside a function alike) is an
edge, and the graph must be acyclic. Inside ``grounding`` the parts rank as the paper builds them:
the scan, then the map, localization, objects, shapes, actions, and last the pipeline, the loop
and the compiled kernels' warm-up; no module imports a part ranked above its own.
"""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx
import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("sim", "kb", "grounding", "dsl", "planner", "ontogeny")

GROUNDING_RANK = {
    "grounding.scan": 0,
    "grounding.map": 1,
    "grounding.localization": 2,
    "grounding.objects": 3,
    "grounding.shapes": 4,
    "grounding.actions": 5,
    "grounding.pipeline": 6,
    "grounding.loop": 7,
    "grounding.jit": 7,
}
"""A part of ``grounding`` -> its rank; a module may import only parts of its own rank or lower."""


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    return {
        module_name(path): path for package in PACKAGES for path in (ROOT / package).rglob("*.py")
    }


def imports(path: Path, known: set[str]) -> set[str]:
    """The project modules a file imports: ``from a.b import c`` is ``a.b.c`` when that is a module,
    else ``a.b``; relative imports resolved against the file's package."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = (
        module_name(path) if path.name == "__init__.py" else module_name(path).rpartition(".")[0]
    )
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join([*anchor, base] if base else anchor)
            targets = [  # a name that is a module is that module, any other the module it is in
                f"{base}.{alias.name}" if f"{base}.{alias.name}" in known else base
                for alias in node.names
            ]
        else:
            continue
        for target in targets:
            while target and target not in known:
                target = target.rpartition(".")[0]
            if target:
                found.add(target)
    return found


def import_graph() -> nx.DiGraph:
    found = modules()
    known = set(found)
    graph = nx.DiGraph()
    graph.add_nodes_from(known)
    for name, path in found.items():
        for target in imports(path, known):
            if (
                target != name
            ):  # ``from grounding.map import X`` in grounding.map.occupancy: a circle
                graph.add_edge(name, target)
    return graph


def rank(module: str) -> int | None:
    for part, value in GROUNDING_RANK.items():
        if module == part or module.startswith(part + "."):
            return value
    return None


def test_no_import_circle_anywhere() -> None:
    cycles = list(nx.simple_cycles(import_graph()))
    shown = [" -> ".join([*cycle, cycle[0]]) for cycle in sorted(cycles, key=len)[:5]]
    assert not cycles, f"{len(cycles)} import circle(s), e.g.:\n" + "\n".join(shown)


def test_grounding_arrows_point_down() -> None:
    graph = import_graph()
    upward = [
        f"{a} (rank {rank(a)}) imports {b} (rank {rank(b)})"
        for a, b in graph.edges
        if a.startswith("grounding.")
        and b.startswith("grounding.")
        and rank(a) is not None
        and rank(b) is not None
        and rank(b) > rank(a)
    ]
    assert not upward, "\n".join(upward)


def test_grounding_top_holds_only_the_loop_pipeline_scan_and_jit() -> None:
    top = {path.stem for path in (ROOT / "grounding").glob("*.py")}
    assert top == {"__init__", "jit", "loop", "pipeline", "scan"}
    assert {
        path.name for path in (ROOT / "grounding").iterdir() if (path / "__init__.py").is_file()
    } == {
        "map",
        "localization",
        "objects",
        "shapes",
        "actions",
    }


def test_every_grounding_module_has_a_rank() -> None:
    assert [m for m in modules() if m.startswith("grounding.") and rank(m) is None] == []


@pytest.mark.parametrize(
    ("importer", "imported"),
    [
        ("grounding.map.occupancy", "grounding.objects.motion"),
        ("grounding.map.integration", "grounding.map.occupancy"),
    ],
)
def test_the_check_sees_a_new_circle_or_upward_arrow(importer: str, imported: str) -> None:
    """The check is not vacuous: one added edge of the kinds it forbids makes it fail."""
    graph = import_graph()
    graph.add_edge(importer, imported)
    circle = not nx.is_directed_acyclic_graph(graph)
    upward = (rank(imported) or 0) > (rank(importer) or 0)
    assert circle or upward
