"""The import floor: the core imports nothing above it, and no modules import each other.

Every ``import`` in every module of the package counts, at the top or inside a function
(a lazy import hides a circle, it does not remove it); ``if TYPE_CHECKING:`` blocks do not
run and are left out.
"""

from __future__ import annotations

import ast
from pathlib import Path

import patina

PACKAGE = Path(patina.__file__).parent
#: The core: the inputs, images, checks and the four methods (and what they stand on).
CORE = ("patina.inputs", "patina.image", "patina.validate", "patina.errors", "patina.progress",
        "patina.specs", "patina.naming", "patina.stains", "patina.weathering",
        "patina.reflection", "patina.propagation")
#: What sits above the core.
ABOVE = ("patina.hosts", "patina.commands", "patina.bridge", "patina.cli")


def _module(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_type_checking(node: ast.If) -> bool:
    return isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING"


def _imports(path: Path) -> set[str]:
    """The patina modules ``path`` imports (``from . import x`` names the submodule x when
    there is one)."""
    name = _module(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child):
                for other in child.orelse:
                    visit(other)
                continue
            if isinstance(child, ast.Import):
                found.update(a.name for a in child.names if a.name.startswith("patina"))
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = package.split(".")
                    base = base[:len(base) - child.level + 1]
                    target = ".".join(base + ([child.module] if child.module else []))
                else:
                    target = child.module or ""
                if not target.startswith("patina"):
                    continue
                for alias in child.names:
                    sub = f"{target}.{alias.name}"
                    found.add(sub if _exists(sub) else target)
            visit(child)

    visit(ast.parse(path.read_text(encoding="utf-8")))
    found.discard(name)
    return found


def _exists(module: str) -> bool:
    rel = Path(*module.split(".")[1:])
    return (PACKAGE / rel).with_suffix(".py").is_file() or (PACKAGE / rel / "__init__.py").is_file()


def _graph() -> dict[str, set[str]]:
    return {_module(p): _imports(p) for p in PACKAGE.rglob("*.py")
            if "samples" not in p.parts and "plugins" not in p.relative_to(PACKAGE).parts}


def _within(module: str, packages: tuple[str, ...]) -> bool:
    return any(module == p or module.startswith(p + ".") for p in packages)


def _parents(module: str) -> set[str]:
    """The packages whose ``__init__`` importing ``module`` runs."""
    parts = module.split(".")
    return {".".join(parts[:i]) for i in range(1, len(parts))}


def test_the_core_imports_nothing_above_it():
    upward = sorted((module, target) for module, targets in _graph().items()
                    if _within(module, CORE) for target in targets if _within(target, ABOVE))
    assert upward == []


def test_no_import_circles():
    graph = _graph()
    # Importing a module runs its packages' __init__ first; a package importing its own
    # submodules is that package's business, not a circle.
    edges = {m: {t for t in targets if t not in _parents(m)} for m, targets in graph.items()}
    circles = []
    state: dict[str, int] = {}

    def walk(node: str, path: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == 1:
                circles.append(path[path.index(nxt):] + [nxt] if nxt in path else [node, nxt])
            elif nxt not in state:
                walk(nxt, [*path, nxt])
        state[node] = 2

    for start in sorted(edges):
        if start not in state:
            walk(start, [start])
    assert circles == []


def test_the_graph_sees_lazy_imports():
    # The test itself: a function-level import counts, a TYPE_CHECKING one does not.
    assert "patina.stains" in _graph()["patina.commands.stains"]
    assert "patina.hosts.roles" in _graph()["patina.hosts.run"]
