"""The package's import graph: no cycle between packages or between modules, and every import
points down the layer order (docs/CONTRACTS.md, "Dependencies"). Imports are read from the source
(module level and inside functions alike), so a lazy import cannot hide a violation.

And the sizes a newcomer can read: a module over MAX_MODULE_LINES says why in its docstring (a line
starting `Size:`); a function or method over MAX_FUNCTION_LINES is a numba kernel (decorated with
numba's njit / jit, whose body is one compiled loop) or is listed in LONG_FUNCTIONS with its reason."""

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


# ----- sizes ---------------------------------------------------------------------------------------
#: A module longer than this (lines) states why in a docstring line starting "Size:".
MAX_MODULE_LINES = 500
#: A function or method longer than this (lines, from `def` to its last line) is a numba kernel or listed below.
MAX_FUNCTION_LINES = 100
#: Functions allowed over MAX_FUNCTION_LINES that are not numba kernels, "module:qualname" -> the reason.
LONG_FUNCTIONS: dict[str, str] = {}


def _is_numba_kernel(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
    """Decorated with numba's njit or jit (`@numba.njit`, `@njit(cache=True)`, `@numba.jit(nopython=True)`)."""
    for d in fn.decorator_list:
        target = d.func if isinstance(d, ast.Call) else d
        name = target.attr if isinstance(target, ast.Attribute) else getattr(target, "id", "")
        if name in ("njit", "jit"):
            return True
    return False


def _long_functions(tree: ast.Module) -> list[tuple[str, int]]:
    """(qualified name, lines) of every function or method, nested ones included, over MAX_FUNCTION_LINES
    that is not a numba kernel."""
    out: list[tuple[str, int]] = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = child.end_lineno - child.lineno + 1
                if lines > MAX_FUNCTION_LINES and not _is_numba_kernel(child):
                    out.append((prefix + child.name, lines))
                visit(child, f"{prefix}{child.name}.")
            elif isinstance(child, ast.ClassDef):
                visit(child, f"{prefix}{child.name}.")
            else:
                visit(child, prefix)

    visit(tree, "")
    return out


def _states_its_size(tree: ast.Module) -> bool:
    doc = ast.get_docstring(tree) or ""
    return any(line.strip().startswith("Size:") and line.strip()[len("Size:"):].strip() for line in doc.splitlines())


def _size_problems(sources: dict[str, str]) -> list[str]:
    """What breaks the size rules in `sources` (module name -> its text)."""
    bad = []
    for module, text in sorted(sources.items()):
        tree = ast.parse(text, module)
        n = len(text.splitlines())
        if n > MAX_MODULE_LINES and not _states_its_size(tree):
            bad.append(f"{module}: {n} lines (over {MAX_MODULE_LINES}) and no 'Size:' line in its docstring saying why")
        for name, lines in _long_functions(tree):
            if f"{module}:{name}" not in LONG_FUNCTIONS:
                bad.append(f"{module}:{name}: {lines} lines (over {MAX_FUNCTION_LINES}), not a numba kernel and not "
                           f"in LONG_FUNCTIONS")
    return bad


def test_a_long_module_says_why_and_a_long_function_is_a_numba_kernel():
    sources = {_module(p): p.read_text() for p in sorted(SRC.rglob("*.py"))}
    assert _size_problems(sources) == [], "split them into named parts, or state the reason:\n" + "\n".join(
        _size_problems(sources))


def test_every_listed_long_function_still_exists_and_is_long():
    sources = {_module(p): p.read_text() for p in sorted(SRC.rglob("*.py"))}
    found = {f"{m}:{name}" for m, text in sources.items() for name, _ in _long_functions(ast.parse(text, m))}
    assert sorted(set(LONG_FUNCTIONS) - found) == []


def test_the_size_checker_finds_a_long_module_and_a_long_function():
    body = "".join(f"    x{i} = {i}\n" for i in range(MAX_FUNCTION_LINES))
    long_fn = f"def f():\n{body}"
    assert _size_problems({"m": long_fn}) == [f"m:f: {MAX_FUNCTION_LINES + 1} lines (over {MAX_FUNCTION_LINES}), "
                                               f"not a numba kernel and not in LONG_FUNCTIONS"]
    method = "class C:\n    def g(self):\n" + "".join(f"    {line}\n" for line in body.splitlines())
    assert [p.split(":")[1] for p in _size_problems({"m": method})] == ["C.g"]
    for decorator in ("@numba.njit(cache=True)", "@njit", "@numba.jit(nopython=True)"):
        assert _size_problems({"m": f"{decorator}\n{long_fn}"}) == []
    filler = "x = 0\n" * MAX_MODULE_LINES
    assert len(_size_problems({"m": f'"""A module."""\n{filler}'})) == 1
    assert _size_problems({"m": f'"""A module.\n\nSize: one compiled kernel.\n"""\n{filler}'}) == []
    assert len(_size_problems({"m": f'"""A module.\n\nSize:\n"""\n{filler}'})) == 1  # a reason, not the word
