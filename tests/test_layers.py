"""The package's import graph: no cycle between packages or between modules, and every import
points down the layer order (docs/CONTRACTS.md, "Dependencies"). Imports are read from the source
(module level and inside functions alike), so a lazy import cannot hide a violation."""

import ast
import collections
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "agrnav"

#: Rank of each top-level part: a module may import parts of a lower or equal rank only (equal =
#: inside the same part). `viz` draws what `bench` and `cli` give it and imports the worlds only.
RANK = {
    "errors": 0, "paper": 0, "folder_lock": 1, "grid": 1, "registry": 1, "config": 1, "traversal": 2,
    "plugins": 1, "provenance": 1,  # the registries pass plugins their own register; provenance imports no part
    "world": 3, "metrics": 3,
    "datasets": 4, "perception": 4, "mapping": 4,
    "training": 5, "planning": 5,
    "sim": 6, "viz": 6,
    "bench": 7,
    "replay": 7,  # recorded data through the simulator's stages: imports sim and below, never bench (nor bench it)
    "cli": 8, "__main__": 9,
    "agrnav": 0,  # the root package itself: its version and folder, it imports no part
}
#: Modules allowed one named import against the order, each with the reason (an open item, not a rule).
EXEMPT: dict[tuple[str, str], str] = {}


def _module(p: Path) -> str:
    parts = list(p.relative_to(SRC.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports() -> dict[str, set[str]]:
    out: dict[str, set[str]] = collections.defaultdict(set)
    for p in SRC.rglob("*.py"):
        m = _module(p)
        for node in ast.walk(ast.parse(p.read_text(), str(p))):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith("agrnav"):
                out[m].add(node.module)
                # `from agrnav.x import y` may name a submodule y
                out[m].update(f"{node.module}.{a.name}" for a in node.names
                              if (SRC.parent / f"{node.module}.{a.name}".replace(".", "/")).with_suffix(".py").exists())
            elif isinstance(node, ast.Import):
                out[m].update(a.name for a in node.names if a.name.startswith("agrnav"))
    return out


def _part(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "agrnav"


def test_the_root_package_imports_no_part():
    assert not any(t != "agrnav" for t in _imports().get("agrnav", ())), _imports().get("agrnav")


def test_every_part_has_a_rank():
    parts = {_part(m) for m in _imports()} | {_part(t) for ts in _imports().values() for t in ts}
    assert parts <= set(RANK), sorted(parts - set(RANK))


def test_imports_point_down_the_layer_order():
    bad = []
    for m, targets in _imports().items():
        for t in targets:
            a, b = _part(m), _part(t)
            if a != b and RANK[b] >= RANK[a] and (m, b) not in EXEMPT:
                bad.append(f"{m} -> {t}")
    assert bad == [], "\n".join(sorted(bad))


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        stack.append(n)
        for t in sorted(graph.get(n, ())):
            if state.get(t) == 1:
                return stack[stack.index(t):] + [t]
            if t not in state:
                found = visit(t)
                if found:
                    return found
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


def test_no_import_cycle_between_parts_or_modules():
    imports = _imports()
    parts: dict[str, set[str]] = collections.defaultdict(set)
    for m, ts in imports.items():
        for t in ts:
            if _part(m) != _part(t) and (m, _part(t)) not in EXEMPT:
                parts[_part(m)].add(_part(t))
    assert _cycle(parts) is None, _cycle(parts)
    # modules: a package's __init__ re-exporting its submodules is not a cycle of code
    mods = {m: {t for t in ts if t != m and not m.startswith(t + ".")} for m, ts in imports.items()}
    assert _cycle(mods) is None, _cycle(mods)


def test_the_checker_finds_a_cycle_and_a_violation():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None
    assert RANK["planning"] > RANK["mapping"] and RANK["bench"] > RANK["sim"]
