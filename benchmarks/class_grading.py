"""How long a class takes to grade, and that it leaves nothing behind.

Not a test: run it by hand from the course checkout, ``python benchmarks/class_grading.py``, on an otherwise idle
machine.  It makes a class of ``--students`` notebooks (the solved and the untouched notebook of every exercise, in
turn, so that the class holds both full and empty marks), grades them as an instructor would --
``twolink-edu grade ... --csv grades.csv --jobs J``, the command line in a process of its own -- and prints the wall
time, the time per notebook, the machine, and what the class run left: processes still running that it started,
and new entries in the temporary folder.  It fails (exit 1) if any solved notebook lost a mark, any untouched one
earned one, or anything was left.
"""

from __future__ import annotations

import argparse
import csv
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

from twolink_edu.grading import assign


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--students", type=int, default=30)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    root = Path.cwd()
    masters = assign.masters(root / "solutions")
    with tempfile.TemporaryDirectory(prefix="class-grading-") as folder:
        work = Path(folder)
        solved = {m.stem: assign.assign(m, work / "assign" / m.stem)["autograder"] / m.name for m in masters}
        notebooks, expected = [], []
        for k in range(args.students):
            master = masters[k % len(masters)]
            full = k % 2 == 0
            source = solved[master.stem] if full else root / "exercises" / master.stem / master.name
            dest = work / "hand-ins" / f"student{k:02d}" / master.name
            dest.parent.mkdir(parents=True)
            shutil.copyfile(source, dest)
            notebooks.append(dest)
            expected.append(full)
        shutil.rmtree(work / "assign")
        temp_before = set(os.listdir(tempfile.gettempdir()))
        out = work / "grades.csv"
        command = ["twolink-edu", "grade", *map(str, notebooks), "--csv", str(out), "--jobs", str(args.jobs)]
        start = time.perf_counter()
        run = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        me = psutil.Process(run.pid)
        started: set[int] = set()
        while run.poll() is None:  # every process of the run, to find any that outlives it
            try:
                started |= {p.pid for p in me.children(recursive=True)}
            except psutil.Error:
                pass
            time.sleep(0.5)
        seconds = time.perf_counter() - start
        errors = run.stderr.read() if run.stderr else ""
        left = [p for p in started if psutil.pid_exists(p) and psutil.Process(p).status() != psutil.STATUS_ZOMBIE]
        temp_left = sorted(set(os.listdir(tempfile.gettempdir())) - temp_before - {work.name})
        with out.open() as f:
            rows = list(csv.DictReader(f))
    wrong = [r["notebook"] for r, full in zip(rows, expected, strict=True) if (r["total"] == r["possible"]) != full]
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, Python {sys.version.split()[0]}"
    )
    print(f"graded {len(rows)} notebooks with --jobs {args.jobs} in {seconds:.1f} s ({seconds / len(rows):.2f} s each)")
    print(f"processes left running: {len(left)}; new entries in {tempfile.gettempdir()}: {temp_left or 'none'}")
    print(f"rows with an unexpected total: {wrong or 'none'}")
    if run.returncode != 0:
        print(f"the class run exited with {run.returncode}: {errors[-2000:]}")
    return 0 if run.returncode == 0 and not left and not temp_left and not wrong and len(rows) == len(notebooks) else 1


if __name__ == "__main__":
    sys.exit(main())
