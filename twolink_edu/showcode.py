"""How the book prints the package's code: :func:`show`.

A function that a graded exercise asks the student to write is shown by its signature and
docstring only, with the exercise that asks for its body: the book derives it, the student
writes it, and the grader checks it (:mod:`twolink_edu.grading.references`).
"""

from __future__ import annotations

import inspect
import textwrap
from typing import Any

from twolink_edu.grading.references import REFERENCES


def graded_as(obj: Any) -> tuple[str, str] | None:
    """``(exercise, question)`` of the graded question whose answer ``obj`` is, or None."""
    target = f"{getattr(obj, '__module__', '')}:{getattr(obj, '__qualname__', '')}"
    for exercise, questions in REFERENCES.items():
        for question, refs in questions.items():
            if target in refs:
                return exercise, question
    return None


def source(obj: Any) -> str:
    """The code the book shows for ``obj``: all of it, or, for a graded answer, its head and docstring."""
    code = textwrap.dedent(inspect.getsource(obj))
    graded = graded_as(obj)
    if graded is None:
        return code
    exercise, question = graded
    tree = __import__("ast").parse(code).body[0]
    head = code.splitlines()[: tree.body[0].lineno - 1]  # the decorators and the def line(s)
    doc = inspect.getdoc(obj)
    indent = " " * (tree.col_offset + 4)
    lines = [*head]
    if doc:
        lines.append(f'{indent}"""' + doc.replace("\n", "\n" + indent) + '"""')
    lines.append(f"{indent}...  # the body: write it in exercises/{exercise}/, question {question[1:]}")
    return "\n".join(lines) + "\n"


def show(obj: Any) -> None:
    """Print :func:`source` of ``obj`` (what the book's cells call to show the package's code)."""
    print(source(obj))
