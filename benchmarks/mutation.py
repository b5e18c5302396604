"""Mutation testing of the core modules: how many single-edit changes of the code do the tests notice?

    python benchmarks/mutation.py                    # run (resumes from the results file), print the table
    python benchmarks/mutation.py --list-survivors   # the mutants no test noticed, with their edits
    python benchmarks/mutation.py --list             # the selected mutants, without running anything
    python benchmarks/mutation.py --rerun-survived   # run the recorded survivors again (after adding tests)
    python benchmarks/mutation.py --table            # the table of the results file, without running anything

A mutant is the module's source with one small edit. For each module in TARGETS the script parses the
source, lists every candidate edit, draws `--per-module` of them with a seeded generator (the same
seed and source give the same mutants) and runs the module's test files against each mutant with
`pytest -x -q`. A mutant is *killed* when the tests fail, error, crash or run past the per-mutant
timeout (a hang or a mutant that is far slower than the original counts as noticed: say so when
quoting the score; the table has its own column for them) and *survives* when they pass.

Edits (one per mutant):
  * arithmetic: + <-> -, * <-> /, ** -> *, // -> /, also in augmented assignments (+= <-> -=, ...);
    unary minus dropped;
  * comparisons: < <-> <=, > <-> >=, == <-> !=, is <-> is not, in <-> not in;
  * constants: an int n -> n + 1, a float x -> 2 x (0.0 -> 1.0), True <-> False;
  * boolean: and <-> or, `not x` -> x; min <-> max;
  * statements inside a function body replaced by `pass`: an `if` without `else` (an `if ... raise`
    guard, an early return), a call statement, an augmented assignment, an assignment into an array
    item or attribute, `continue` / `break`;
  * return values: `return x` -> `return None`.
Not mutated: docstrings and strings, f-strings, the arguments of a `raise` (message text),
annotations, decorators (their arguments are compile options such as numba's `cache=True`), and
floats below 1e-3 in size (round-off guards, whose doubling changes behaviour only at inputs that
no test can hit on purpose).

Each mutant runs against a private copy of `src/` in a temporary folder (PYTHONPATH points there;
the real files are never edited; a check before the first mutant makes sure `import agrnav` finds the
copy and not the editable install), with no bytecode written and a fresh, empty NUMBA_CACHE_DIR per
mutant, so that neither a stale .pyc nor a stale numba cache (whose index goes by file time stamps,
and which does not notice that a kernel of another file changed) can hide an edit. The unmutated copy
must pass every mapped test file first (the baseline; its time sets the timeout).

Why not mutmut: mutmut (version 3) does not mutate decorated functions, so every `@numba.njit`
kernel (the optimiser's cost terms, the ESDF transform, the metrics' histogram) would be skipped,
and it runs the tests in its own copied tree, which fits our src/ layout and editable install only
with extra set-up. The mutator here is small: an AST walk that records each candidate edit as a
replacement of one source span (the rest of the file stays byte-identical).

Results go to a JSON file (default benchmarks/results/mutation.json), written after every mutant;
a run skips the mutants already recorded for the same module source (its SHA-256), so an
interrupted run resumes. Mutants judged *equivalent* (no input can tell them from the original) are
listed, each with a one-line reason, in benchmarks/mutation_equivalent.txt and left out of the score.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import hashlib
import json
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "agrnav"
DEFAULT_RESULTS = ROOT / "benchmarks" / "results" / "mutation.json"
DEFAULT_EQUIVALENT = ROOT / "benchmarks" / "mutation_equivalent.txt"

#: module (relative to src/agrnav) -> the test files that exercise it.
TARGETS: dict[str, list[str]] = {
    "planning/optimizer.py": ["tests/planning/test_optimizer.py"],
    "planning/bspline.py": ["tests/planning/test_bspline.py"],
    "sim/energy.py": ["tests/sim/test_energy.py"],
    "metrics.py": ["tests/test_metrics.py"],
    "planning/speed_compensation.py": ["tests/planning/test_speed_compensation.py", "tests/planning/test_planner.py"],
    "bench/stats.py": ["tests/bench/test_stats.py"],
    "mapping/esdf.py": ["tests/mapping/test_esdf.py"],
    # The paper's numbers (Table 2 powers, the mode rule's thresholds) are the energy model's defaults.
    "paper.py": ["tests/sim/test_energy.py"],
}

#: Floats smaller than this in size are round-off guards and are not mutated (module doc).
MIN_FLOAT = 1e-3


# ----- candidate edits -------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class Mutant:
    module: str
    line: int
    col: int
    end_line: int
    end_col: int
    kind: str
    replacement: str
    original: str

    @property
    def id(self) -> str:
        return f"{self.module}:{self.line}:{self.col}:{self.kind}"

    def describe(self, width: int = 100) -> str:
        o = " ".join(self.original.split())
        r = " ".join(self.replacement.split())
        text = f"{o}  ->  {r}"
        return text if len(text) <= width else text[:width - 3] + "..."


_BINOP = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult, ast.Pow: ast.Mult,
          ast.FloorDiv: ast.Div}
_CMPOP = {ast.Lt: ast.LtE, ast.LtE: ast.Lt, ast.Gt: ast.GtE, ast.GtE: ast.Gt, ast.Eq: ast.NotEq,
          ast.NotEq: ast.Eq, ast.Is: ast.IsNot, ast.IsNot: ast.Is, ast.In: ast.NotIn, ast.NotIn: ast.In}
_OPNAME = {ast.Add: "add", ast.Sub: "sub", ast.Mult: "mul", ast.Div: "div", ast.Pow: "pow", ast.FloorDiv: "floordiv",
           ast.Lt: "lt", ast.LtE: "le", ast.Gt: "gt", ast.GtE: "ge", ast.Eq: "eq", ast.NotEq: "ne", ast.Is: "is",
           ast.IsNot: "isnot", ast.In: "in", ast.NotIn: "notin"}
_SWAP_CALLS = {"min": "max", "max": "min"}


def _mutated_constant(value):
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 1
    if isinstance(value, float):
        if value == 0.0:
            return 1.0
        if abs(value) < MIN_FLOAT:
            return None
        return 2.0 * value
    return None


class _Collector(ast.NodeVisitor):
    """Walks a module and records every candidate edit as (node span, replacement text)."""

    def __init__(self, module: str, source: str) -> None:
        self.module = module
        self.source = source
        self.mutants: list[Mutant] = []
        self._function_depth = 0

    # -- helpers
    def _segment(self, node) -> str:
        return ast.get_source_segment(self.source, node) or ""

    def _add(self, node, kind: str, replacement: str) -> None:
        self.mutants.append(Mutant(self.module, node.lineno, node.col_offset, node.end_lineno, node.end_col_offset,
                                   kind, replacement, self._segment(node)))

    def _add_expr(self, node, kind: str, new_node) -> None:
        # Parenthesised, so that the edit never changes how the surrounding expression parses.
        self._add(node, kind, "(" + ast.unparse(new_node) + ")")

    # -- skipped parts
    def visit_JoinedStr(self, node) -> None:  # f-strings: message text
        return

    def visit_Raise(self, node) -> None:  # the exception and its message
        return

    def visit_AnnAssign(self, node) -> None:
        if node.value is not None:
            self.visit(node.value)

    def _visit_function(self, node) -> None:
        # Decorators, argument annotations and the return annotation are skipped; defaults are not.
        for d in node.args.defaults + [d for d in node.args.kw_defaults if d is not None]:
            self.visit(d)
        self._function_depth += 1
        body = node.body
        if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                and isinstance(body[0].value.value, str):
            body = body[1:]  # the docstring
        for stmt in body:
            self.visit(stmt)
        self._function_depth -= 1

    visit_FunctionDef = _visit_function
    visit_AsyncFunctionDef = _visit_function

    def visit_ClassDef(self, node) -> None:
        body = node.body
        if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                and isinstance(body[0].value.value, str):
            body = body[1:]
        for stmt in body:
            self.visit(stmt)

    def visit_Module(self, node) -> None:
        body = node.body
        if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                and isinstance(body[0].value.value, str):
            body = body[1:]
        for stmt in body:
            if isinstance(stmt, (ast.Import, ast.ImportFrom)):
                continue
            self.visit(stmt)

    # -- statements
    def _drop(self, node, kind: str = "drop") -> None:
        if self._function_depth > 0:
            self._add(node, kind, "pass")

    def visit_If(self, node) -> None:
        if not node.orelse:
            self._drop(node, "drop-if")
        self.generic_visit(node)

    def visit_Expr(self, node) -> None:
        if isinstance(node.value, ast.Call):
            self._drop(node, "drop-call")
        self.generic_visit(node)

    def visit_AugAssign(self, node) -> None:
        self._drop(node, "drop-augassign")
        op = type(node.op)
        if op in _BINOP:
            new = ast.AugAssign(target=node.target, op=_BINOP[op](), value=node.value)
            self._add(node, f"augop-{_OPNAME[op]}", ast.unparse(new))
        self.generic_visit(node)

    def visit_Assign(self, node) -> None:
        if all(isinstance(t, (ast.Subscript, ast.Attribute)) for t in node.targets):
            self._drop(node, "drop-store")
        self.generic_visit(node)

    def visit_Continue(self, node) -> None:
        self._drop(node, "drop-continue")

    def visit_Break(self, node) -> None:
        self._drop(node, "drop-break")

    def visit_Return(self, node) -> None:
        if node.value is not None and not (isinstance(node.value, ast.Constant) and node.value.value is None):
            self._add(node, "return-none", "return None")
        self.generic_visit(node)

    # -- expressions
    def visit_BinOp(self, node) -> None:
        op = type(node.op)
        if op in _BINOP:
            self._add_expr(node, f"binop-{_OPNAME[op]}", ast.BinOp(left=node.left, op=_BINOP[op](), right=node.right))
        self.generic_visit(node)

    def visit_UnaryOp(self, node) -> None:
        if isinstance(node.op, ast.Not):
            self._add_expr(node, "drop-not", node.operand)
        elif isinstance(node.op, ast.USub) and not isinstance(node.operand, ast.Constant):
            self._add_expr(node, "drop-neg", node.operand)
        self.generic_visit(node)

    def visit_BoolOp(self, node) -> None:
        new_op = ast.Or() if isinstance(node.op, ast.And) else ast.And()
        self._add_expr(node, "boolop", ast.BoolOp(op=new_op, values=node.values))
        self.generic_visit(node)

    def visit_Compare(self, node) -> None:
        for i, op in enumerate(node.ops):
            t = type(op)
            if t in _CMPOP:
                ops = list(node.ops)
                ops[i] = _CMPOP[t]()
                suffix = f"{i}" if len(node.ops) > 1 else ""
                self._add_expr(node, f"cmp-{_OPNAME[t]}{suffix}",
                               ast.Compare(left=node.left, ops=ops, comparators=node.comparators))
        self.generic_visit(node)

    def visit_Call(self, node) -> None:
        if isinstance(node.func, ast.Name) and node.func.id in _SWAP_CALLS:
            self._add(node.func, "call-swap", _SWAP_CALLS[node.func.id])
        self.generic_visit(node)

    def visit_Constant(self, node) -> None:
        new = _mutated_constant(node.value)
        if new is not None:
            self._add(node, "const", repr(new))


def candidates(module: str, source: str) -> list[Mutant]:
    c = _Collector(module, source)
    c.visit(ast.parse(source))
    seen: set[str] = set()
    out = []
    for m in sorted(c.mutants, key=lambda m: (m.line, m.col, m.kind)):
        if m.id in seen:  # two edits of one kind at one place (never expected); keep the first
            continue
        seen.add(m.id)
        out.append(m)
    return out


def apply(source: str, m: Mutant) -> str:
    lines = source.splitlines(keepends=True)
    starts = [0]
    for line in lines:
        starts.append(starts[-1] + len(line))

    def offset(line: int, col: int) -> int:  # ast columns are UTF-8 byte offsets
        text = lines[line - 1]
        return starts[line - 1] + len(text.encode("utf-8")[:col].decode("utf-8"))

    a, b = offset(m.line, m.col), offset(m.end_line, m.end_col)
    out = source[:a] + m.replacement + source[b:]
    ast.parse(out)  # every mutant must still be valid Python
    return out


def select(module: str, source: str, per_module: int, seed: int) -> list[Mutant]:
    cands = candidates(module, source)
    rng = random.Random(f"{seed}:{module}")
    chosen = cands if per_module <= 0 or per_module >= len(cands) else rng.sample(cands, per_module)
    return sorted(chosen, key=lambda m: (m.line, m.col, m.kind))


# ----- equivalent mutants -------------------------------------------------------------------------------

def load_equivalent(path: Path) -> dict[str, str]:
    """`ID  reason` per line ('#' starts a comment line); every entry must give a reason."""
    out: dict[str, str] = {}
    if not path.is_file():
        return out
    for n, raw in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        parts = line.split(None, 1)
        if len(parts) < 2 or not parts[1].strip():
            raise SystemExit(f"{path}:{n}: expected 'ID  reason', found {raw!r}")
        out[parts[0]] = parts[1].strip()
    return out


# ----- running -----------------------------------------------------------------------------------------

def _sha(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _load_results(path: Path) -> dict:
    if path.is_file():
        return json.loads(path.read_text(encoding="utf-8"))
    return {"format": 1, "mutants": {}}


def _save_results(path: Path, results: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(results, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    os.replace(tmp, path)


class Sandbox:
    """A private copy of src/ in a temporary folder, and the runs of pytest against it."""

    def __init__(self) -> None:
        self.dir = Path(tempfile.mkdtemp(prefix="agrnav-mutation-"))
        self.src = self.dir / "src"
        shutil.copytree(ROOT / "src", self.src, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))

    def close(self) -> None:
        shutil.rmtree(self.dir, ignore_errors=True)

    def _env(self, numba_cache: Path) -> dict:
        env = dict(os.environ)
        env["PYTHONPATH"] = str(self.src)
        env["PYTHONDONTWRITEBYTECODE"] = "1"
        env["NUMBA_CACHE_DIR"] = str(numba_cache)
        env.pop("NUMBA_DISABLE_JIT", None)
        return env

    def check_import(self) -> None:
        cache = Path(tempfile.mkdtemp(prefix="numba-", dir=self.dir))
        out = subprocess.run([sys.executable, "-c", "import agrnav; print(agrnav.__file__)"], cwd=ROOT,
                             env=self._env(cache), capture_output=True, text=True, check=True).stdout.strip()
        shutil.rmtree(cache, ignore_errors=True)
        if not Path(out).resolve().is_relative_to(self.src.resolve()):
            raise SystemExit(f"import agrnav found {out}, not the sandbox copy under {self.src}")

    def run_tests(self, tests: list[str], timeout_s: float) -> tuple[str, float, str]:
        """(outcome, seconds, detail): outcome 'passed', 'failed', 'error', 'crash' or 'timeout'."""
        cache = Path(tempfile.mkdtemp(prefix="numba-", dir=self.dir))
        cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *tests]
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, cwd=ROOT, env=self._env(cache), stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, start_new_session=True)
        try:
            out, _ = proc.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)  # the whole session: pytest and anything it started
            out, _ = proc.communicate()
            shutil.rmtree(cache, ignore_errors=True)
            return "timeout", time.perf_counter() - t0, f"no result within {timeout_s:.0f} s"
        dt = time.perf_counter() - t0
        shutil.rmtree(cache, ignore_errors=True)
        rc = proc.returncode
        failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", out, re.MULTILINE)
        detail = failed[0] if failed else out.strip().splitlines()[-1] if out.strip() else ""
        if rc == 0:
            return "passed", dt, ""
        if rc == 1:
            return "failed", dt, detail
        if rc < 0:
            return "crash", dt, f"signal {-rc}"
        if rc == 5:
            raise SystemExit(f"pytest collected no tests from {tests}: the mapping in TARGETS is wrong")
        return "error", dt, detail


_STATUS = {"failed": "killed", "error": "killed", "crash": "killed", "timeout": "timeout", "passed": "survived"}


def run(args, selected: dict[str, list[Mutant]], sources: dict[str, str], results: dict, equivalent: dict) -> None:
    box = Sandbox()
    try:
        box.check_import()
        todo: list[tuple[str, Mutant]] = []
        for module, mutants in selected.items():
            sha = _sha(sources[module])
            for m in mutants:
                rec = results["mutants"].get(m.id)
                fresh = rec is not None and rec.get("module_sha") == sha and rec.get("tests") == TARGETS[module]
                if m.id in equivalent and not args.include_equivalent:
                    continue
                if fresh and not (args.rerun_survived and rec["status"] == "survived"):
                    continue
                todo.append((module, m))
        print(f"{len(todo)} mutants to run", flush=True)
        baselines: dict[str, float] = {}
        for i, (module, m) in enumerate(todo, 1):
            tests = TARGETS[module]
            target = box.src / "agrnav" / module
            if module not in baselines:
                outcome, dt, detail = box.run_tests(tests, timeout_s=1800)
                if outcome != "passed":
                    raise SystemExit(f"baseline of {module} does not pass ({outcome}: {detail})")
                baselines[module] = dt
                print(f"baseline {module}: {dt:.1f} s", flush=True)
            timeout = max(args.timeout, args.timeout_factor * baselines[module])
            original = sources[module]
            target.write_text(apply(original, m), encoding="utf-8")
            try:
                outcome, dt, detail = box.run_tests(tests, timeout)
            finally:
                target.write_text(original, encoding="utf-8")
            status = _STATUS[outcome]
            results["mutants"][m.id] = {
                "module": module, "line": m.line, "kind": m.kind, "original": m.original,
                "replacement": m.replacement, "status": status, "outcome": outcome, "detail": detail,
                "seconds": round(dt, 2), "tests": tests, "module_sha": _sha(original)}
            _save_results(args.results, results)
            print(f"[{i}/{len(todo)}] {status:8s} {dt:6.1f} s  {m.id}  {m.describe(70)}"
                  + (f"  ({detail})" if detail and status != "survived" else ""), flush=True)
    finally:
        box.close()


# ----- reporting ----------------------------------------------------------------------------------------

def table(selected: dict[str, list[Mutant]], sources: dict[str, str], results: dict, equivalent: dict) -> str:
    rows = []
    tot = dict(mutants=0, killed=0, timeout=0, survived=0, equivalent=0, pending=0)
    for module, mutants in selected.items():
        sha = _sha(sources[module])
        c = dict(mutants=len(mutants), killed=0, timeout=0, survived=0, equivalent=0, pending=0)
        for m in mutants:
            rec = results["mutants"].get(m.id)
            if m.id in equivalent:
                c["equivalent"] += 1
            elif rec is None or rec.get("module_sha") != sha:
                c["pending"] += 1
            else:
                c[rec["status"]] += 1
        for k in tot:
            tot[k] += c[k]
        rows.append((module, c))
    rows.append(("total", tot))

    def score(c) -> str:
        den = c["killed"] + c["timeout"] + c["survived"]
        return f"{100.0 * (c['killed'] + c['timeout']) / den:5.1f} %" if den else "    -"

    head = "| module | mutants | killed | timeout | survived | equivalent | score |"
    lines = [head, "|---|---:|---:|---:|---:|---:|---:|"]
    for module, c in rows:
        name = f"**{module}**" if module == "total" else f"`{module}`"
        lines.append(f"| {name} | {c['mutants']} | {c['killed']} | {c['timeout']} | {c['survived']} | "
                     f"{c['equivalent']} | {score(c)} |")
    if tot["pending"]:
        lines.append(f"({tot['pending']} mutants not run yet)")
    lines.append("score = (killed + timeout) / (mutants - equivalent); a timeout counts as killed")
    return "\n".join(lines)


def list_survivors(selected, sources, results, equivalent) -> None:
    n = 0
    for module, mutants in selected.items():
        sha = _sha(sources[module])
        src_lines = sources[module].splitlines()
        for m in mutants:
            rec = results["mutants"].get(m.id)
            if m.id in equivalent or rec is None or rec.get("module_sha") != sha or rec["status"] != "survived":
                continue
            n += 1
            print(f"{m.id}\n    line: {src_lines[m.line - 1].strip()}\n    edit: {m.describe(200)}")
    print(f"{n} survivors (equivalent mutants excluded)")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-module", type=int, default=24, help="mutants drawn per module (0 = every candidate)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--module", action="append", choices=sorted(TARGETS), help="only this module (repeatable)")
    ap.add_argument("--only", action="append", default=[], metavar="ID",
                    help="run these mutant ids (any candidate, drawn or not; repeatable)")
    ap.add_argument("--results", type=Path, default=DEFAULT_RESULTS)
    ap.add_argument("--equivalent", type=Path, default=DEFAULT_EQUIVALENT)
    ap.add_argument("--timeout", type=float, default=60.0, help="per-mutant timeout floor, s")
    ap.add_argument("--timeout-factor", type=float, default=5.0, help="per-mutant timeout in baseline runs")
    ap.add_argument("--rerun-survived", action="store_true", help="run the recorded survivors again")
    ap.add_argument("--include-equivalent", action="store_true", help="run the equivalent ones too")
    ap.add_argument("--list", action="store_true", help="print the selected mutants and exit")
    ap.add_argument("--list-survivors", action="store_true", help="print the survivors and exit")
    ap.add_argument("--table", action="store_true", help="print the table of the results file and exit")
    ap.add_argument("--count", action="store_true", help="print the number of candidates per module and exit")
    args = ap.parse_args(argv)

    modules = args.module or list(TARGETS)
    sources = {mod: (PACKAGE / mod).read_text(encoding="utf-8") for mod in TARGETS}
    if args.count:
        for mod in modules:
            print(f"{mod}: {len(candidates(mod, sources[mod]))} candidates")
        return
    if args.only:
        every = {m.id: m for mod in modules for m in candidates(mod, sources[mod])}
        missing = [i for i in args.only if i not in every]
        if missing:
            raise SystemExit(f"no such mutant: {missing}")
        selected = {}
        for i in args.only:
            selected.setdefault(every[i].module, []).append(every[i])
    else:
        selected = {mod: select(mod, sources[mod], args.per_module, args.seed) for mod in modules}
    equivalent = load_equivalent(args.equivalent)
    every_id = {m.id for mod in TARGETS for m in candidates(mod, sources[mod])}
    for mid in equivalent:
        if mid not in every_id:  # the source changed under it: look at the entry again
            print(f"note: equivalent entry {mid} matches no candidate of the current source", file=sys.stderr)
    results = _load_results(args.results)

    if args.list:
        for ms in selected.values():
            for m in ms:
                print(f"{m.id}  {m.describe()}")
        return
    if args.list_survivors:
        list_survivors(selected, sources, results, equivalent)
        return
    if args.table:
        print(table(selected, sources, results, equivalent))
        return
    run(args, selected, sources, results, equivalent)
    print(table(selected, sources, results, equivalent))


if __name__ == "__main__":
    main()
