"""Durations in the book are measured: each long cell says how long it took on the reference run, and the prose
promises no time a test does not check.

The reference run is the book's own build in both modes (``python -m twolink_edu.book.cell_times`` records it in
``book/cell_times.json``).  A cell that took :data:`~twolink_edu.book.cell_times.THRESHOLD` seconds or more there
opens with a comment saying what it does and a line with its times; each line is checked against the record, and a
cell whose code changed since it was timed fails until its chapter is timed again.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from twolink_edu.book import cell_times
from twolink_edu.book.cell_times import LINE, duration, fingerprint, long_cells, source_of, split, timing_line
from twolink_edu.book.site import chapters

ROOT = Path(__file__).resolve().parents[1]
BOOK = ROOT / "book"
RECORD = json.loads((BOOK / cell_times.RECORD).read_text())
CHAPTERS = chapters(BOOK)
AGAIN = "time it again: python -m twolink_edu.book.cell_times {}"


def test_durations_read_as_a_reader_plans():
    assert [duration(s) for s in (0.04, 4.24, 9.96, 41.4, 59.6, 185.0, 3600.0)] == [
        "0.0 s", "4.2 s", "10.0 s", "41 s", "1 min 0 s", "3 min 5 s", "60 min 0 s"
    ]  # fmt: skip
    line = timing_line(41.4, 185.0, "2-core AMD EPYC")
    assert line == "# Reference run (2-core AMD EPYC): 41 s in quick mode, 3 min 5 s at full scale."
    assert LINE.match(line)["full"] == "3 min 5 s"


def test_a_timing_line_is_found_only_in_the_opening_comments_and_comments_leave_the_fingerprint_alone():
    line = timing_line(6.0, 70.0, "2-core X")
    code = "# Trains a learner.\n" + line + "\nx = 1"
    assert split(code) == (line, "# Trains a learner.\nx = 1")
    assert fingerprint(code) == fingerprint("# Trains a learner.\nx = 1") == fingerprint("# Trains it.\nx = 1")
    assert split("x = 1\n" + line) == (None, "x = 1\n" + line)  # below the code: not the cell's opening line
    assert fingerprint("# Trains a learner.\nx = 2") != fingerprint("# Trains a learner.\nx = 1")
    assert fingerprint("f(a,b)  # a note\n") == fingerprint("f(\n    a, b\n)")  # comments and layout change no time
    assert fingerprint("%matplotlib inline") != fingerprint("%matplotlib widget")


def test_writing_the_lines_puts_each_under_the_cells_own_comment(tmp_path):
    nb = {"cells": [
        {"cell_type": "code", "id": "a", "source": ["# Trains it.\n", "x = 1"]},
        {"cell_type": "code", "id": "b", "source": ["y = 2"]},
        {"cell_type": "code", "id": "c", "source": ["z = 3"]},
    ]}  # fmt: skip
    (tmp_path / "05_x.ipynb").write_text(json.dumps(nb))
    cells = {"a": {"quick": 6.0, "full": 70.0}, "b": {"quick": 0.5, "full": 9.0}, "c": {"quick": 0.1, "full": 0.2}}
    record = {"machine": "2-core X", "chapters": {"05_x.ipynb": {"cells": cells}}}
    assert cell_times.write_lines(tmp_path, record) == ["05_x.ipynb b"]  # it needs a comment saying what it does
    assert cell_times.write_lines(tmp_path, record) == ["05_x.ipynb b"]  # written once, not stacked up
    got = [source_of(c) for c in json.loads((tmp_path / "05_x.ipynb").read_text())["cells"]]
    assert got == [
        "# Trains it.\n# Reference run (2-core X): 6.0 s in quick mode, 1 min 10 s at full scale.\nx = 1",
        "# Reference run (2-core X): 0.5 s in quick mode, 9.0 s at full scale.\ny = 2",
        "z = 3",
    ]


def test_the_record_covers_every_chapter_on_one_machine():
    assert RECORD["schema"] == cell_times.SCHEMA
    assert sorted(RECORD["chapters"]) == sorted(p.name for p in CHAPTERS)
    assert set(RECORD["build"]) == {"quick", "full"}
    for entry in RECORD["chapters"].values():
        assert re.fullmatch(r"[0-9a-f]{40}", entry["commit"]) and entry["alongside"] >= 1


@pytest.mark.parametrize("path", CHAPTERS, ids=lambda p: p.stem)
def test_each_long_cell_says_what_it_does_and_how_long_it_took(path):
    nb = json.loads(path.read_text())
    code = {c["id"]: source_of(c) for c in nb["cells"] if c["cell_type"] == "code"}
    timed = RECORD["chapters"][path.name]["cells"]
    new = sorted(set(code) - set(timed))
    assert not new, f"{path.name}: cells {new} were never timed; " + AGAIN.format(path.name[:2])
    long = long_cells(RECORD, path.name)
    for cid, source in code.items():
        where = f"{path.name} cell {cid}"
        assert fingerprint(source) == timed[cid]["source"], f"{where} changed since it was timed; " + AGAIN.format(
            path.name[:2]
        )  # any cell: a change can make a short cell long
        line, rest = split(source)
        if cid not in long and line is None:
            continue
        assert line is not None, f"{where} took {timed[cid]} s: it must open with its timing line; " + AGAIN.format(
            path.name[:2]
        )
        assert line == timing_line(timed[cid]["quick"], timed[cid]["full"], RECORD["machine"]), where
        assert rest.startswith("# ") and not rest.startswith("# Reference run"), f"{where}: say what the cell does"


def _markdown(path: Path) -> str:
    return "\n".join(source_of(c) for c in json.loads(path.read_text())["cells"] if c["cell_type"] == "markdown")


def test_chapter_00_and_the_readme_give_the_builds_times_as_recorded():
    quick, full = (duration(RECORD["build"][mode]["seconds"]) for mode in ("quick", "full"))
    intro = " ".join(_markdown(BOOK / "00_how_to_read.ipynb").split())
    assert f"ran in {quick} this way, against {full} at full scale" in intro
    assert RECORD["machine"] in intro
    readme = (ROOT / "README.md").read_text()
    assert f"| {quick} / {full} |" in readme and f"({full} here)" in readme


DURATION = re.compile(r"\b(\d+(\.\d+)?\s?(ms|s|min|h)\b|seconds?\b|minutes?\b|hours?\b|instant\w*)", re.I)
RUNNING = re.compile(r"\b(takes?|took|taking|ran|finish\w*|lasts?|wait\w*|builds?|built)\b", re.I)
CHECKED = {
    ("00", "ran in "): "the builds' times, against the record (test above)",
    ("00", "Every cell that took 5 s or more"): "the threshold of the timing lines (test above)",
    ("00", "never waits more than 5 s"): "the grader's time limit (test below)",
}
"""Sentences that speak of how long something takes, and what checks each."""


def test_chapter_00_shows_a_real_timing_line_and_the_readme_the_threshold():
    intro = _markdown(BOOK / "00_how_to_read.ipynb")
    example = re.search(r"```python\n(# .*\n# Reference run.*)\n```", intro)[1]
    ddpg = [source_of(c) for c in json.loads((BOOK / "05_ddpg.ipynb").read_text())["cells"] if c["cell_type"] == "code"]
    assert any(source.startswith(example + "\n") for source in ddpg), (
        "chapter 00's example is not chapter 05's training cell's opening lines: copy them from it, as they are now"
    )
    assert f"A cell that took {cell_times.THRESHOLD:g} s or more" in (ROOT / "README.md").read_text()
    assert f"Every cell that took {cell_times.THRESHOLD:g} s or more" in " ".join(intro.split())


def test_chapter_00_states_the_graders_time_limit():
    from twolink_edu.grading.checks import TIME_LIMIT

    assert f"never waits more than {TIME_LIMIT:g} s for your function" in _markdown(BOOK / "00_how_to_read.ipynb")


def test_no_prose_promises_a_duration_no_test_checks():
    found = []
    for path in CHAPTERS:
        text = re.sub(r"\$\$.*?\$\$|\$[^$]*\$|```.*?```", " ", _markdown(path), flags=re.S)
        for sentence in re.split(r"(?<=[.:;!?])\s+", " ".join(text.split())):
            if DURATION.search(sentence) and RUNNING.search(sentence):
                if not any(path.name.startswith(ch) and key in sentence for ch, key in CHECKED):
                    found.append(f"{path.name}: {sentence}")
    advice = "durations promised in prose: measure them (a timing line) or check them in a test:\n"
    assert not found, advice + "\n".join(found)
