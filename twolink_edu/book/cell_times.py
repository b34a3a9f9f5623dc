"""How long the book's cells took on a reference run, and the line at the top of each long cell that says so.

A cell that took :data:`THRESHOLD` seconds or more in either mode on the reference run opens with a comment that
says what it does, then its times::

    # Trains DDPG for 20 episodes (100 at full scale), then evaluates its final actor.
    # Reference run (2-core AMD EPYC): 41 s in quick mode, 3 min 5 s at full scale.

so that a reader knows before running it.  The reference run is the book's own build, ``twolink-edu book build
--quick`` and ``twolink-edu book build`` (chapters executed two at a time), made and written into the chapters by::

    python -m twolink_edu.book.cell_times            # every chapter, and the two builds' times
    python -m twolink_edu.book.cell_times 05 07      # these chapters again, after changing them

from the course checkout.  The record, ``book/cell_times.json``, keeps each cell's seconds in both modes with a
fingerprint of its code (comments and layout left out), the machine, the date and the commit; a test checks every
timing line against it, and that no long cell has changed since it was timed.
"""

from __future__ import annotations

import argparse
import hashlib
import io
import json
import os
import re
import sys
import tempfile
import time
import tokenize
from datetime import UTC, datetime
from pathlib import Path

from twolink_edu.book import site
from twolink_edu.runs import git_commit, platform_fingerprint

THRESHOLD = 5.0
"""Seconds in either mode from which a cell must say how long it takes."""
RECORD = "cell_times.json"
"""The record's name, in the book's folder."""
SCHEMA = 1
LINE = re.compile(
    r"^# Reference run \((?P<machine>[^)]+)\): (?P<quick>.+?) in quick mode, (?P<full>.+?) at full scale\.$"
)


def duration(seconds: float) -> str:
    """``4.2 s``, ``41 s``, ``3 min 5 s``: the precision a reader needs to plan, no more."""
    if seconds < 10:
        return f"{seconds:.1f} s"
    whole = round(seconds)
    return f"{whole} s" if whole < 60 else f"{whole // 60} min {whole % 60} s"


def machine() -> str:
    """This machine in a few words: its cores and CPU model, e.g. ``2-core AMD EPYC``."""
    cpu = re.sub(r"\((R|TM)\)|\bCPU\b|\bProcessor\b|@.*$", "", platform_fingerprint()["cpu"])
    return f"{os.cpu_count() or 1}-core {' '.join(cpu.split())}"


def timing_line(quick: float, full: float, where: str) -> str:
    """The comment a long cell carries: its times in both modes on the reference run's machine."""
    return f"# Reference run ({where}): {duration(quick)} in quick mode, {duration(full)} at full scale."


def _opening(lines: list[str]) -> int:
    """How many lines the comment block that opens a cell has (where a timing line may stand)."""
    return next((k for k, text in enumerate(lines) if not text.startswith("#")), len(lines))


def split(source: str) -> tuple[str | None, str]:
    """A code cell's timing line (None if it has none) and its source without that line."""
    lines = source.split("\n")
    for k in range(_opening(lines)):
        if LINE.match(lines[k]):
            return lines[k], "\n".join(lines[:k] + lines[k + 1 :])
    return None, source


def fingerprint(source: str) -> str:
    """What the record remembers of a cell's source: a hash of its code's tokens, so that comments (what the cell
    does, its timing line) and layout, which change no time, leave it as it was."""
    try:
        tokens = [
            tok.string if tok.type not in (tokenize.INDENT, tokenize.DEDENT) else tokenize.tok_name[tok.type]
            for tok in tokenize.generate_tokens(io.StringIO(source).readline)
            if tok.type not in (tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.ENDMARKER)
        ]
    except (tokenize.TokenError, SyntaxError):  # not Python (a cell magic): its text
        tokens = [source]
    return hashlib.sha256("\x00".join(tokens).encode()).hexdigest()[:16]


def cell_seconds(nb: dict) -> dict[str, float]:
    """Seconds each code cell of an executed notebook took, from the timestamps nbclient records in its metadata."""
    out = {}
    for cell in nb["cells"]:
        stamps = cell.get("metadata", {}).get("execution", {})
        if cell["cell_type"] == "code" and "iopub.execute_input" in stamps and "shell.execute_reply" in stamps:
            start, end = (datetime.fromisoformat(stamps[k]) for k in ("iopub.execute_input", "shell.execute_reply"))
            out[cell["id"]] = round((end - start).total_seconds(), 2)
    return out


def source_of(cell: dict) -> str:
    return "".join(cell["source"]) if isinstance(cell["source"], list) else cell["source"]


def is_long(times: dict) -> bool:
    """Whether a cell's recorded times (``quick``, ``full``) reach :data:`THRESHOLD` in either mode."""
    return max(times["quick"], times["full"]) >= THRESHOLD


def long_cells(record: dict, chapter: str) -> dict[str, dict]:
    """The cells of ``chapter`` that took :data:`THRESHOLD` seconds or more in either mode."""
    return {cid: t for cid, t in record["chapters"].get(chapter, {}).get("cells", {}).items() if is_long(t)}


def write_lines(book_dir: Path, record: dict) -> list[str]:
    """Put each long cell's timing line into its chapter (replacing the one it has); returns the cells that still need
    a comment saying what they do, above the line."""
    missing = []
    for chapter, entry in record["chapters"].items():
        path = book_dir / chapter
        nb = json.loads(path.read_text())
        changed = False
        for cell in nb["cells"]:
            t = entry["cells"].get(cell["id"])
            if cell["cell_type"] != "code" or t is None:
                continue
            old, rest = split(source_of(cell))
            if old is None and not is_long(t):
                continue
            new = timing_line(t["quick"], t["full"], record["machine"])
            lines = rest.split("\n")
            at = _opening(lines)
            if at == 0:
                missing.append(f"{chapter} {cell['id']}")
            text = "\n".join(lines[:at] + [new] + lines[at:])
            if text != source_of(cell):
                cell["source"] = text.splitlines(keepends=True)
                changed = True
        if changed:
            path.write_text(json.dumps(nb, indent=1, ensure_ascii=False) + "\n")
    return missing


def measure(book_dir: Path, chapters: list[str] | None = None, jobs: int = 2) -> dict:
    """Build the site in both modes from ``book_dir`` (only ``chapters``, if given) and return the record, updated:
    the builds' times only when every chapter was built."""
    found = site.chapters(book_dir)
    chosen = [p for p in found if chapters is None or p.name[:2] in chapters]
    if not chosen:
        raise ValueError(f"no chapter of {book_dir} starts with {chapters}")
    path = book_dir / RECORD
    record = json.loads(path.read_text()) if path.exists() else {"schema": SCHEMA, "build": {}, "chapters": {}}
    record.update(schema=SCHEMA, machine=machine(), platform=platform_fingerprint())
    seconds: dict[str, dict[str, dict[str, float]]] = {}
    when, commit = datetime.now(UTC).strftime("%Y-%m-%d"), git_commit()
    with tempfile.TemporaryDirectory(prefix="twolink-times-") as tmp:
        src = Path(tmp) / "book"
        src.mkdir()
        for p in chosen:
            (src / p.name).write_bytes(p.read_bytes())
        for mode in ("quick", "full"):
            start = time.perf_counter()
            site.build(
                Path(tmp) / mode,
                quick=mode == "quick",
                book_dir=src,
                jobs=jobs,
                on_executed=lambda p, nb, mode=mode: seconds.setdefault(mode, {}).__setitem__(p.name, cell_seconds(nb)),
            )
            if len(chosen) == len(found):
                record["build"][mode] = {"seconds": round(time.perf_counter() - start, 1), "date": when, "jobs": jobs}
    for p in chosen:
        nb = json.loads(p.read_text())
        cells = {
            c["id"]: {
                "quick": seconds["quick"][p.name][c["id"]],
                "full": seconds["full"][p.name][c["id"]],
                "source": fingerprint(source_of(c)),
            }
            for c in nb["cells"]
            if c["cell_type"] == "code"
        }
        alongside = min(jobs, len(chosen))  # chapters executed at a time
        record["chapters"][p.name] = {"date": when, "commit": commit, "alongside": alongside, "cells": cells}
    record["chapters"] = dict(sorted(record["chapters"].items()))
    return record


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m twolink_edu.book.cell_times",
        description=(
            "Time every code cell of the book: build the web edition in quick mode and at full scale, two chapters at "
            f"a time, as `twolink-edu book build` does (the whole book takes about as long as both builds). Writes "
            f"the record, BOOK/{RECORD}, and rewrites the chapters in place: each cell that took {THRESHOLD:g} s or "
            "more in either mode gets, under the comment that says what it does, the line '# Reference run "
            "(MACHINE): T in quick mode, T at full scale.'. Run it in the course checkout after changing a chapter's "
            "code; a test fails until you do."
        ),
    )
    parser.add_argument("chapters", nargs="*", help="chapter numbers to time again (default: all), e.g. 05 A1")
    parser.add_argument("--book", default="book", help="the chapters' folder (default: book/ here)")
    args = parser.parse_args(argv)
    book_dir = Path(args.book)
    if not book_dir.is_dir():
        print(f"error: no folder {book_dir}: run this in the course checkout, or pass --book", file=sys.stderr)
        return 2
    record = measure(book_dir, args.chapters or None)
    (book_dir / RECORD).write_text(json.dumps(record, indent=1) + "\n")
    for cell in write_lines(book_dir, record):
        print(f"{cell}: add a comment above its timing line that says what the cell does", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
