"""The book shows the package's code, but never the body of a function a graded exercise asks the student to write."""

import ast
import importlib
import inspect
import json
import re
import textwrap
from pathlib import Path

import pytest

from twolink_edu.grading.references import REFERENCES
from twolink_edu.showcode import graded_as, source

ROOT = Path(__file__).resolve().parents[1]
ALL_REFS = sorted({ref for qs in REFERENCES.values() for refs in qs.values() for ref in refs})


def _resolve(ref: str):
    module, _, qualname = ref.partition(":")
    obj = importlib.import_module(module)
    for part in qualname.split("."):
        obj = getattr(obj, part)
    return obj


@pytest.mark.parametrize("ref", ALL_REFS)
def test_every_reference_exists_and_its_body_is_hidden(ref):
    obj = _resolve(ref)
    assert graded_as(obj) is not None
    shown = source(obj)
    code = textwrap.dedent(inspect.getsource(obj))
    fn = ast.parse(code).body[0]
    statements = fn.body[1:] if ast.get_docstring(fn) else fn.body  # the body after the docstring
    body = code.splitlines()[statements[0].lineno - 1 :]
    leaked = [line.strip() for line in body if len(line.strip()) > 8 and line.strip() in shown]
    assert not leaked, f"the book would print the answer of a graded question: {leaked}"
    assert "write it in exercises/" in shown


def test_other_code_is_shown_whole():
    from twolink_edu.algos import ddpg

    assert source(ddpg.DDPG.learn) == textwrap.dedent(inspect.getsource(ddpg.DDPG.learn))


def test_the_book_prints_code_only_through_show():
    for path in sorted((ROOT / "book").glob("*.ipynb")):
        for cell in json.loads(path.read_text())["cells"]:
            text = "".join(cell["source"])
            if cell["cell_type"] == "code" and "getsource(" in text:
                targets = re.findall(r"getsource\(([\w.]+)\)", text)
                assert targets == ["config"], f"{path.name} prints code with getsource: use showcode.show ({targets})"
