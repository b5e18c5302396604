"""Citations stay inside the repository, and every cited document, section, row and entry exists.

The code cites `docs/facts.md section N`, `docs/bad_inputs.md row N` and `docs/<name>.md, "Entry"`;
notes kept outside the repository (FACTS.md, BAD_INPUTS.md, DESIGN.md, ../shared, "issue N") are
invisible to users and must not be cited.

And README's architecture table matches the tree: every part of the package has a row, and every file
a row names exists in that part.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
THIS = Path(__file__).resolve()

#: Citations of files or notes outside the repository. Case matters for the file names, so that
#: docs/facts.md and docs/bad_inputs.md are not caught; "issue N" in any case.
OUTSIDE = [
    re.compile(r"FACTS\.md"),
    re.compile(r"BAD_INPUTS"),
    re.compile(r"DESIGN\.md"),
    re.compile(r"\.\./shared\b"),
    re.compile(r"/work/shared\b"),
    re.compile(r"\bissues?\s+#?\d", re.IGNORECASE),
]

#: `docs/name.md` (optionally in backticks), then what the citation points at.
DOC_REF = re.compile(r"docs/([A-Za-z0-9_.-]+\.md)`?")
SECTION_REF = re.compile(r"docs/facts\.md`?,?\s+(?:section|sec\.)\s+(\d+)")
ROW_REF = re.compile(r"docs/bad_inputs\.md`?,?\s+rows?\s+(\d+(?:\s*(?:-|,|and)\s*\d+)*)")
NAME_REF = re.compile(r"docs/([A-Za-z0-9_.-]+\.md)`?\s*(?:,\s*|\(\s*)?\"([^\"\n]{1,80})\"")


def _text_files(*tops: Path) -> list[Path]:
    out = []
    for top in tops:
        paths = [top] if top.is_file() else sorted(p for p in top.rglob("*") if p.is_file())
        for p in paths:
            if p.resolve() == THIS or "__pycache__" in p.parts or any(q.endswith(".egg-info") for q in p.parts):
                continue  # build output (pip's egg-info copies the README as it was at install time)
            data = p.read_bytes()
            if b"\0" in data:
                continue  # binary (checkpoint weights)
            try:
                data.decode("utf-8")
            except UnicodeDecodeError:
                continue
            out.append(p)
    return out


def _flat(text: str) -> str:
    """Line breaks (with a comment marker on the next line) as single spaces, so that a citation
    wrapped over two lines of a docstring or comment reads as one."""
    return re.sub(r"\s*\n\s*(?:#:?\s*)?", " ", text)


SRC_FILES = _text_files(ROOT / "src")
OTHER_FILES = _text_files(ROOT / "tests", ROOT / "benchmarks", DOCS, ROOT / "README.md")


def _rel(p: Path) -> str:
    return str(p.relative_to(ROOT))


def _outside_hits(files: list[Path]) -> list[str]:
    hits = []
    for p in files:
        for lineno, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1):
            for pat in OUTSIDE:
                if pat.search(line):
                    hits.append(f"{_rel(p)}:{lineno}: {line.strip()}")
    return hits


def test_src_cites_nothing_outside_the_repository():
    assert SRC_FILES, "found no files under src/"
    assert _outside_hits(SRC_FILES) == []


def test_tests_benchmarks_docs_cite_nothing_outside_the_repository():
    assert _outside_hits(OTHER_FILES) == []


def _anchors(doc: Path) -> set[str]:
    """Entry names of a document: heading texts, bold labels and the start of each bullet."""
    names = set()
    for line in doc.read_text(encoding="utf-8").splitlines():
        s = line.strip()
        if s.startswith("#"):
            names.add(s.lstrip("#").strip())
        for m in re.finditer(r"\*\*([^*]+)\*\*", s):
            names.add(m.group(1).strip().rstrip(".:").strip())
        if s.startswith("- "):
            names.add(s[2:].strip())
    return names


def _has_anchor(anchors: set[str], name: str) -> bool:
    return any(a == name or a.startswith(name + " ") or a.startswith(name + ":") for a in anchors)


def _citations(files: list[Path]):
    for p in files:
        yield p, _flat(p.read_text(encoding="utf-8"))


CITING = SRC_FILES + [p for p in OTHER_FILES if p.parent != DOCS]


def test_every_cited_doc_exists():
    cited = {}
    for p, text in _citations(CITING):
        for m in DOC_REF.finditer(text):
            cited.setdefault(m.group(1), set()).add(_rel(p))
    assert cited, "expected docs/ citations in the code"
    missing = {name: sorted(where) for name, where in cited.items() if not (DOCS / name).is_file()}
    assert missing == {}


def test_cited_facts_sections_exist():
    headings = re.findall(r"^## (\d+)\. ", (DOCS / "facts.md").read_text(encoding="utf-8"), re.MULTILINE)
    assert headings == ["1", "2", "3", "4"]
    bad = [f"{_rel(p)}: section {m.group(1)}" for p, text in _citations(CITING)
           for m in SECTION_REF.finditer(text) if m.group(1) not in headings]
    assert bad == []


def test_cited_bad_input_rows_exist():
    rows = set(re.findall(r"^\| (\d+) \|", (DOCS / "bad_inputs.md").read_text(encoding="utf-8"), re.MULTILINE))
    assert rows == {str(i) for i in range(1, 31)}
    bad = []
    for p, text in _citations(CITING):
        for m in ROW_REF.finditer(text):
            for a, b in re.findall(r"(\d+)(?:\s*-\s*(\d+))?", m.group(1)):
                for n in range(int(a), int(b or a) + 1):
                    if str(n) not in rows:
                        bad.append(f"{_rel(p)}: row {n}")
    assert bad == []


def test_cited_entries_exist():
    bad = []
    n = 0
    for p, text in _citations(CITING):
        for m in NAME_REF.finditer(text):
            doc = DOCS / m.group(1)
            n += 1
            if doc.is_file() and not _has_anchor(_anchors(doc), m.group(2)):
                bad.append(f'{_rel(p)}: {m.group(1)}, "{m.group(2)}"')
    assert n > 0
    assert bad == []


@pytest.mark.parametrize("pattern, text", [
    (0, "see FACTS.md section 4"), (1, "BAD_INPUTS row 3"), (2, "DESIGN.md section 1"),
    (3, "../shared/FACTS.md"), (5, "(issue 4, section 1)"), (5, "Issue 3 section 2"),
])
def test_outside_patterns_catch_the_old_citations(pattern, text):
    assert OUTSIDE[pattern].search(text)


@pytest.mark.parametrize("text", ["docs/facts.md section 4", "docs/bad_inputs.md row 16", "a shared face",
                                  "the issue radii", "docs/decisions.md"])
def test_outside_patterns_leave_repository_citations_alone(text):
    assert not any(p.search(text) for p in OUTSIDE)


def _architecture_rows() -> list[tuple[list[str], str]]:
    """(parts named in the first column, the second column) of each row of README's `## Architecture` table."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("\n## Architecture\n", 1)[1].split("\n## ", 1)[0]
    rows = []
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("| `agrnav.") and len(cells) == 2:
            rows.append((re.findall(r"`agrnav\.(\w+)`", cells[0]), cells[1]))
    return rows


def test_the_readme_architecture_table_names_every_part():
    src = ROOT / "src" / "agrnav"
    parts = {p.name for p in src.iterdir() if (p / "__init__.py").is_file()}
    parts |= {p.stem for p in src.glob("*.py") if p.stem not in ("__init__", "__main__")}
    named = {part for row, _ in _architecture_rows() for part in row}
    assert sorted(parts - named) == [], "parts without a row in README's architecture table"
    assert sorted(named - parts) == [], "rows for parts that do not exist"


def test_the_readme_architecture_table_names_only_files_that_exist():
    src = ROOT / "src" / "agrnav"
    rows = _architecture_rows()
    assert len(rows) > 10
    missing = [f"agrnav.{'/'.join(parts)}: {name}" for parts, cell in rows
               for name in re.findall(r"`([\w/]+\.py)`", cell)
               if not any((src / part / name).is_file() or (src / name).is_file() for part in parts)]
    assert missing == []
