"""docs/EQUATIONS.md stays true: every file, function/class and test it names exists; and docs/DESIGN.md's
package table lists every module there is, and no module that is not.

The index's table cells name code as `path.py:Name` or `path.py:Class.method` (also a module-level constant)
and tests as `path.py::test_name` (or `path.py::TestClass::test_name`); other files as a bare `path`.
Names are looked up with `ast` in the file's source, so nothing is imported (no ROS, no Pinocchio).
The numbered-equations table must have exactly one row for each of the paper's equations (1)-(31), each
naming at least one piece of code and one test.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
INDEX = REPO / "docs" / "EQUATIONS.md"
DESIGN = REPO / "docs" / "DESIGN.md"
N_EQUATIONS = 31  # numbered equations of the paper's source (Section III)

# `file` | `file.py:Name[.attr]` | `file.py::test[::test]`
REF = re.compile(r"`([\w./-]+\.(?:py|md|yaml|xml))(?:(::|:)([A-Za-z_][\w.:]*))?`")
EQ_ROW = re.compile(r"^\|\s*\((\d+)\)\s*\|")


def _definitions(body: list[ast.stmt]) -> dict[str, ast.AST]:
    """Names a module or class body defines: functions, classes and assigned names."""
    out: dict[str, ast.AST] = {}
    for node in body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            out[node.name] = node
        elif isinstance(node, ast.Assign):
            for target in node.targets:
                if isinstance(target, ast.Name):
                    out[target.id] = node
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out[node.target.id] = node
    return out


def has_name(path: Path, dotted: list[str]) -> bool:
    """Whether `path` defines dotted[0], and each further part inside the class before it."""
    body: list[ast.stmt] = ast.parse(path.read_text(), filename=str(path)).body
    for i, part in enumerate(dotted):
        node = _definitions(body).get(part)
        if node is None:
            return False
        if i < len(dotted) - 1:
            if not isinstance(node, ast.ClassDef):
                return False
            body = node.body
    return True


def index_problems(index: Path, repo: Path = REPO) -> list[str]:
    """Every reference of the index's tables that does not resolve, as 'line N: reason'."""
    problems: list[str] = []
    for n, line in enumerate(index.read_text().splitlines(), start=1):
        if not line.startswith("|"):
            continue
        for rel, sep, name in REF.findall(line):
            path = repo / rel
            if not path.is_file():
                problems.append(f"line {n}: no file {rel}")
            elif sep == "::":
                if not name.split("::")[-1].startswith("test"):
                    problems.append(f"line {n}: {rel}::{name} is not a test name")
                elif not has_name(path, name.split("::")):
                    problems.append(f"line {n}: no test {name} in {rel}")
            elif sep == ":" and not has_name(path, name.split(".")):
                problems.append(f"line {n}: no {name} in {rel}")
    return problems


def equation_rows(index: Path) -> dict[int, list[str]]:
    """Rows of the numbered-equations table by equation number (several if repeated)."""
    rows: dict[int, list[str]] = {}
    for line in index.read_text().splitlines():
        m = EQ_ROW.match(line)
        if m:
            rows.setdefault(int(m.group(1)), []).append(line)
    return rows


def coverage_problems(index: Path) -> list[str]:
    """Equations missing, repeated, or whose row names no code or no test."""
    rows = equation_rows(index)
    problems = [f"({eq}) has no row" for eq in range(1, N_EQUATIONS + 1) if eq not in rows]
    problems += [f"({eq}) is not an equation of the paper" for eq in rows if not 1 <= eq <= N_EQUATIONS]
    for eq, lines in sorted(rows.items()):
        if len(lines) > 1:
            problems.append(f"({eq}) has {len(lines)} rows")
        cells = lines[0].split("|")
        code = cells[4] if len(cells) > 4 else ""
        tests = cells[5] if len(cells) > 5 else ""
        if not any(sep == ":" for _, sep, _ in REF.findall(code)) and "not implemented" not in code:
            problems.append(f"({eq}) names no code (nor says 'not implemented')")
        if not any(sep == "::" for _, sep, _ in REF.findall(tests)):
            problems.append(f"({eq}) names no test")
    return problems


def design_problems(design: Path, repo: Path = REPO) -> list[str]:
    """Packages of src/ without a row in DESIGN.md's package table, modules of src/<pkg>/<pkg>/ its row does
    not name, and modules it names that do not exist."""
    text = design.read_text()
    table = text[text.index("## Packages"):].split("\n## ")[0]
    rows = {}
    for line in table.splitlines():
        m = re.match(r"^\|\s*`(\w+)`\s*\|", line)
        if m:
            rows[m.group(1)] = set(re.findall(r"(?<![\w*])(\w+\.py)\b", line))
    problems = []
    for pkg_xml in sorted((repo / "src").glob("*/package.xml")):
        pkg = pkg_xml.parent.name
        if pkg not in rows:
            problems.append(f"package {pkg} has no row")
            continue
        modules = {p.name for p in (pkg_xml.parent / pkg).glob("*.py") if p.name != "__init__.py"}
        problems += [f"{pkg}: {m} not listed" for m in sorted(modules - rows[pkg])]
        problems += [f"{pkg}: {m} listed but absent" for m in sorted(rows[pkg] - modules)]
    return problems


def test_design_lists_every_module() -> None:
    assert design_problems(DESIGN) == []


def test_design_check_reports_planted_omissions(tmp_path: Path) -> None:
    text = DESIGN.read_text().replace("`leg_momentum.py` ", "")
    text = text.replace("`touchdowns.py` (how feet land on stairs)", "`touchdowns.py`, `ghost.py`")
    text = re.sub(r"^\| `biped_gait` \|.*\n", "", text, flags=re.M)
    planted = tmp_path / "DESIGN.md"
    planted.write_text(text)
    assert design_problems(planted) == [
        "biped_bringup: ghost.py listed but absent",
        "package biped_gait has no row",
        "biped_mpc: leg_momentum.py not listed",
    ]


def test_index_exists_and_has_references() -> None:
    refs = REF.findall(INDEX.read_text())
    assert len(refs) > 50, "the index names almost nothing: the checks below would pass vacuously"


def test_every_reference_resolves() -> None:
    assert index_problems(INDEX) == []


def test_every_numbered_equation_has_one_row_with_code_and_test() -> None:
    assert coverage_problems(INDEX) == []


def test_planted_bad_rows_are_reported(tmp_path: Path) -> None:
    dyn, mpc = "src/biped_mpc/biped_mpc/dynamics.py", "src/biped_mpc/biped_mpc/mpc.py"
    good = f"`{dyn}:continuous_b`"
    good_test = "`src/biped_mpc/test/test_dynamics.py::test_skew_is_cross_product`"
    planted = tmp_path / "EQUATIONS.md"
    planted.write_text(
        "text outside tables is not checked: `src/no_such_file.py:nothing`\n"
        "| eq. | label | what | code | checked by | departs |\n"
        "|---|---|---|---|---|---|\n"
        f"| (1) | eq:a | ok | {good}<br>`{mpc}:ConvexMpc.condense` | {good_test} | |\n"
        f"| (2) | eq:b | bad file | `src/biped_mpc/biped_mpc/no_such.py:f` | {good_test} | |\n"
        f"| (3) | eq:c | bad function | `{dyn}:no_such_function` | {good_test} | |\n"
        f"| (4) | eq:d | bad method | `{mpc}:ConvexMpc.no_such_method` | {good_test} | |\n"
        f"| (5) | eq:e | bad test | {good} | `src/biped_mpc/test/test_dynamics.py::test_no_such_test` | |\n"
        f"| (6) | eq:f | function as test | {good} | `src/biped_mpc/test/test_dynamics.py::_state_rows` | |\n"
        f"| (7) | eq:g | attribute of a function | `{dyn}:skew.x` | {good_test} | |\n"
        f"| (8) | eq:h | no code | prose only | {good_test} | |\n"
        f"| (8) | eq:h | repeated | {good} | no test | |\n"
    )
    problems = index_problems(planted)
    assert problems == [
        "line 5: no file src/biped_mpc/biped_mpc/no_such.py",
        "line 6: no no_such_function in src/biped_mpc/biped_mpc/dynamics.py",
        "line 7: no ConvexMpc.no_such_method in src/biped_mpc/biped_mpc/mpc.py",
        "line 8: no test test_no_such_test in src/biped_mpc/test/test_dynamics.py",
        "line 9: src/biped_mpc/test/test_dynamics.py::_state_rows is not a test name",
        "line 10: no skew.x in src/biped_mpc/biped_mpc/dynamics.py",
    ]
    coverage = coverage_problems(planted)
    assert "(9) has no row" in coverage and "(31) has no row" in coverage
    assert "(8) has 2 rows" in coverage
    assert "(8) names no code (nor says 'not implemented')" in coverage
    assert not any(p.startswith(("(1) ", "(2) ", "(5) ")) for p in coverage)
