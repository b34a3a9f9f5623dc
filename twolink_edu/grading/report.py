"""A grade as the grader reports it: each test's outcome, each question's points and how they were earned."""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from twolink_edu.grading.wire import one_line


def printable(path: str) -> str:
    """A path as the report prints it: as it is, or quoted with its control characters escaped (a name that holds a
    line break cannot start a line of the report)."""
    return path if path.isprintable() else ascii(path)


@dataclass(frozen=True)
class TestOutcome:
    """One test of a question: its name (hidden tests are numbered, not named), whether it passed, and why not."""

    label: str
    passed: bool
    hidden: bool
    message: str = ""


NOT_WRITTEN = "the function is not written yet"
"""What :func:`checks.call` says of a function that still returns None: a question not attempted."""


@dataclass
class QuestionResult:
    """One question: points scored of points possible, and why a test failed.

    ``tests`` holds every test's outcome; ``scored_by``: "hidden" when the points come from the hidden tests
    only (the public ones give feedback), "public" in a practice grade, which has no hidden tests.
    """

    name: str
    score: float
    possible: float
    failures: list[str] = field(default_factory=list)
    tests: list[TestOutcome] = field(default_factory=list)
    scored_by: str = ""

    def lines(self) -> list[str]:
        """The report's lines under the question's score: how its points were earned, and each test."""
        if not self.tests:
            return [f"    | {one_line(f, 400)}" for f in self.failures]
        out = [f"    | {one_line(f, 400)}" for f in self.failures if f.startswith("scored 0")]
        if all(not t.passed and NOT_WRITTEN in t.message for t in self.tests):
            called = re.search(r"(\w+)\(", self.tests[0].message)
            name = f"`{called.group(1)}`" if called else "the function"
            return [*out, f"    | not attempted: {name} returns None ({NOT_WRITTEN}: replace the `...`)"]
        scoring = [t for t in self.tests if t.hidden == (self.scored_by == "hidden")]
        passed = sum(t.passed for t in scoring)
        if self.scored_by == "hidden":
            public = [t for t in self.tests if not t.hidden]
            out.append(f"    points from the hidden tests (inputs drawn for this grading): {passed} of {len(scoring)} "
                       f"passed; the public tests give feedback only: {sum(t.passed for t in public)} of "
                       f"{len(public)} passed")  # fmt: skip
        else:
            out.append(f"    points from the tests given (no hidden tests: a practice grade): {passed} of "
                       f"{len(scoring)} passed")  # fmt: skip
        for t in self.tests:
            out.append(f"    {'passed' if t.passed else 'FAILED'}  {t.label}" + ("" if t.passed else f": {t.message}"))
        return out


@dataclass
class Report:
    """The grade of one notebook."""

    notebook: str
    questions: list[QuestionResult]
    cell_errors: list[str] = field(default_factory=list)
    problem: str | None = None
    """Set when grading stopped early or the notebook could not be graded as a whole."""
    exercise: str = ""
    tests_from: str = ""
    isolation: str = ""
    seed: int | None = None
    """The seed of the hidden tests' inputs (``grade --seed`` grades with the same inputs again)."""
    """Empty when the student's code ran in the operating system's sandbox; else why it did not."""

    @property
    def score(self) -> float:
        return sum(q.score for q in self.questions)

    @property
    def possible(self) -> float:
        return sum(q.possible for q in self.questions)

    def text(self, verbose: bool = True) -> str:
        """The report: one block, every line of it written here (student text is quoted, one line each)."""
        lines = [f"Grading {printable(self.notebook)}" + (f" as exercise {self.exercise}" if self.exercise else "")]
        if self.tests_from:
            lines.append(f"   tests: {one_line(self.tests_from, 400)}")
        if self.seed is not None and any(q.scored_by == "hidden" for q in self.questions):
            lines.append(f"   hidden tests' inputs drawn from seed {self.seed} (--seed {self.seed} draws them again)")
        if self.isolation:
            lines.append(f"!! not isolated: {self.isolation}")
        if self.problem:
            lines.append(f"!! {one_line(self.problem, 400)}")
        for err in self.cell_errors:
            lines.append(f"!! {one_line(err, 400)}")
        for q in self.questions:
            mark = "passed" if q.score == q.possible and not q.failures else "FAILED"
            lines.append(f"{q.name}: {q.score:g} / {q.possible:g}  {mark}")
            if verbose:
                lines.extend(q.lines())
        lines.append(f"Total: {self.score:g} / {self.possible:g}")
        return "\n".join(lines)
