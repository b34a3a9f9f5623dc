"""The results chapters' prose states no measured number: measurements are printed by the code beside them.

A number typed into a markdown cell cannot follow the runs: quick mode, another machine or a new set of
committed runs would contradict it.  So in chapters 05-10 and appendix A1, a number in prose (outside maths
and code) with a decimal point or a percent sign, or a count of episodes, steps or seconds, must be one of
the book's fixed values -- a configuration default, a criterion's level, a claim quoted from the paper --
and every measured one is printed by a code cell.
"""

from __future__ import annotations

import re
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
RESULTS_CHAPTERS = sorted(p for p in (ROOT / "book").glob("*.ipynb") if re.match(r"(0[5-9]|1[01]|A1)_", p.name))
CODE_AND_MATHS = re.compile(r"\$\$.*?\$\$|\$[^$]*\$|```.*?```|`[^`]*`", re.S)
NUMBER = re.compile(r"(?<![\w.§-])(\d+\.\d+|\d+ ?%|\d+(?= (?:episodes?|steps?|seconds?|s\b|minutes?)))(?![\w.]\d)")
CRITERION_LEVELS = {"90", "95", "100"}
"""Percent levels the book's criteria and bands use: 90 % success, 95 % bands and intervals, 100 %."""


def fixed_values() -> set[str]:
    """The numbers prose may state: every learner's configuration defaults and the paper's claimed numbers."""
    from twolink_edu.algos import a3c, ddpg, ppo
    from twolink_edu.algos.settings import describe_config
    from twolink_edu.book.verdicts import CLAIMS

    values = {str(v) for cfg in (ddpg.Config(), ddpg.Config.fig7(), a3c.Config(), ppo.Config())
              for _, v, _ in describe_config(cfg)}  # fmt: skip
    values |= {n for claim in CLAIMS for n in re.findall(r"\d+(?:\.\d+)?", claim.text)}  # "about 150 episodes"
    values |= {"2000", "300", "100", "0.1", "2", "1"}  # the budget, the episode cap, the evaluation set, schedule ends
    values |= {"20", "60"}  # quick mode's budget; the most a reach-and-hold earns (also Fig. 2's 60-step runs)
    from twolink_edu.stats import ALPHA

    values |= {f"{100 * ALPHA:g}", f"{100 * (1 - 2 * 0.5**5):g}"}  # the tests' level; 5 seeds' interval of a median
    return values


def numbers_in_prose(path: Path) -> list[tuple[int, str, str]]:
    """``(cell, number, context)`` for each number in the notebook's markdown, outside maths, code and headings."""
    found = []
    for i, cell in enumerate(nbformat.read(path, as_version=4).cells):
        if cell.cell_type != "markdown":
            continue
        text = re.sub(r"^#.*$", " ", CODE_AND_MATHS.sub(" ", cell.source), flags=re.M)
        for m in NUMBER.finditer(text):
            context = " ".join(text[max(0, m.start() - 40) : m.end() + 20].split())
            found.append((i, m.group(1), context))
    return found


@pytest.mark.parametrize("path", RESULTS_CHAPTERS, ids=lambda p: p.stem)
def test_a_results_chapter_prints_its_measurements_instead_of_stating_them(path):
    allowed = fixed_values()
    stated = [
        (i, n, context)
        for i, n, context in numbers_in_prose(path)
        if n.rstrip(" %") not in allowed and not (n.endswith("%") and n.rstrip(" %") in CRITERION_LEVELS)
    ]
    assert not stated, (
        f"{path.name} states numbers in prose that no code prints: "
        + "; ".join(f"cell {i}: {n!r} in '...{c}...'" for i, n, c in stated)
        + " -- print them from the runs in a code cell, and refer to the printed lines"
    )


def test_the_prose_check_catches_a_measured_number(tmp_path):
    """The check can fail: a chapter that types a measurement into its prose is caught."""
    nb = nbformat.v4.new_notebook(
        cells=[nbformat.v4.new_markdown_cell("DDPG reaches 96 % success after 241 episodes.")]
    )
    path = tmp_path / "05_fake.ipynb"
    nbformat.write(nb, path)
    stated = {n for _, n, _ in numbers_in_prose(path)}
    assert stated == {"96 %", "241"}
    assert "241" not in fixed_values() and "96" not in fixed_values()


PROMISED_DURATION = re.compile(
    r"\bin\s+seconds\b|\bunder\s+a\s+minute\b|\babout\s+a\s+minute\b|\ba\s+few\s+(?:seconds|minutes)\b"
    r"|\bwithin\s+(?:seconds|a\s+minute)\b",
    re.IGNORECASE,
)
"""A duration promised in words: the machine does not keep such promises; a measured time (with the machine) does."""


@pytest.mark.parametrize("path", sorted((ROOT / "book").glob("*.ipynb")), ids=lambda p: p.stem)
def test_no_chapter_promises_a_duration_in_words(path):
    found = [
        (i, m.group(0))
        for i, cell in enumerate(nbformat.read(path, as_version=4).cells)
        if cell.cell_type == "markdown"
        for m in PROMISED_DURATION.finditer(cell.source)
    ]
    assert not found, f"{path.name} promises durations: {found} -- state a measured time and its machine instead"
