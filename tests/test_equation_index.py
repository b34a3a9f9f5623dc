"""The equation index of appendix A2: every equation of the paper, where it is derived, its code and its test."""

import ast
import inspect
import json
import re
from pathlib import Path

import pytest

from twolink_edu.book.show import EQ_TAG, equation_tags, resolve

ROOT = Path(__file__).resolve().parents[1]
INDEX = ROOT / "book" / "A2_equations.ipynb"


def _rows() -> list[dict]:
    """The rows of A2's tables: the equation (or None), where it is derived, the code and the test named."""
    rows = []
    for cell in json.loads(INDEX.read_text())["cells"]:
        for line in "".join(cell["source"]).splitlines():
            if not line.startswith("| ") or "`" not in line:
                continue
            cols = [c.strip() for c in line.strip("|").split(" | ")]
            eq = int(cols[0]) if cols[0].isdigit() else None
            where = cols[-3]
            codes = re.findall(r"`([\w.]+:[\w.]+)`", cols[-2])
            test = re.findall(r"`(tests/[\w/.]+::\w+)`", cols[-1])
            rows.append({"eq": eq, "where": where, "codes": codes, "test": test[0] if test else None, "line": line})
    return rows


def _covers(line: str, eq: int) -> bool:
    return any(int(a) <= eq <= int(b or a) for a, b in EQ_TAG.findall(line))


def _chapter(where: str) -> Path:
    return next((ROOT / "book").glob(f"{where.split()[0]}_*.ipynb"))


def _markdown(path: Path) -> str:
    return "\n".join(
        "".join(c["source"]) for c in json.loads(path.read_text())["cells"] if c["cell_type"] == "markdown"
    )


ROWS = _rows()


def test_every_equation_of_the_paper_has_a_row():
    assert sorted(r["eq"] for r in ROWS if r["eq"] is not None) == list(range(1, 17))
    assert len([r for r in ROWS if r["eq"] is None]) >= 12  # the derived results


@pytest.mark.parametrize("row", ROWS, ids=lambda r: r["line"][:60])
def test_each_row_names_code_with_its_tag_and_a_test_that_exist(row):
    assert row["codes"] and row["test"], f"a row needs code and a test: {row['line']}"
    for ref in row["codes"]:
        obj = resolve(ref)  # exists
        if row["eq"] is not None:
            assert any(_covers(line, row["eq"]) for line in inspect.getsource(obj).splitlines()), (
                f"{ref} has no `# Eq. {row['eq']}` tag"
            )
    path, name = row["test"].split("::")
    tree = ast.parse((ROOT / path).read_text())
    assert name in {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}, f"no test {row['test']}"


@pytest.mark.parametrize("row", ROWS, ids=lambda r: r["line"][:60])
def test_the_chapter_cited_has_the_section_and_states_the_equation(row):
    chapter, section = row["where"].split()
    text = _markdown(_chapter(row["where"]))
    number = section.lstrip("§")
    assert re.search(rf"^## {re.escape(number)} ", text, flags=re.M), f"chapter {chapter} has no section {section}"
    if row["eq"] is not None:
        stated = [m for m in re.finditer(r"\*\*Eqs?\. (\d+)(?:[–-](\d+))?\*\*", text)
                  if int(m.group(1)) <= row["eq"] <= int(m.group(2) or m.group(1))]  # fmt: skip
        assert stated, f"chapter {chapter} never states **Eq. {row['eq']}**"


def test_every_tag_in_the_package_is_in_the_index():
    listed = {(ref, r["eq"]) for r in ROWS if r["eq"] is not None for ref in r["codes"]}
    tagged = {(ref, eq) for eq, refs in equation_tags().items() for ref in refs}
    assert set(range(1, 17)) <= {eq for _, eq in tagged}, "an equation of the paper has no tagged line"
    assert not tagged - listed, f"tagged in the package, not in the index of A2: {sorted(tagged - listed)}"
