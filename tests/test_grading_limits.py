"""Limits per notebook, not per process: memory, processes, disk, files and shared memory of the whole sandbox.

Each test is a flood that went through before (its docstring says how much); now the cell that floods fails or is
stopped, and the answers keep their marks.  Where the kernel's control groups (cgroup v2 with memory and pids
delegated) are not available -- as on a machine whose cgroups are v1 -- the grader's own count holds instead
(:mod:`twolink_edu.grading.limits`): these tests run either way.
"""

from __future__ import annotations

import pytest
from test_grading_cheats import _answer
from test_grading_isolation import needs_sandbox

from twolink_edu.grading import isolation, limits
from twolink_edu.grading.grade import grade

pytestmark = [pytest.mark.usefixtures("in_the_checkout"), needs_sandbox]
FULL = 18.0  # exercise 05_ddpg: six questions of 3 points


def _graded_with(solved, tmp_path, flood: str):
    report = grade(_answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", append=flood), cell_timeout=60)
    assert report.score == FULL and not report.problem, report.text()  # the answers above the flood keep theirs
    return report


def test_memory_held_by_many_processes_is_one_notebooks(solved, tmp_path, monkeypatch):
    """Before: 36 children of 256 MiB each held 9 GiB at once (the limit was per process)."""
    monkeypatch.setattr(limits, "NOTEBOOK_MEMORY", 1 << 30)  # as if the notebook's share were 1 GiB
    flood = (
        "import os, time\n"
        "for _ in range(8):\n"
        "    if os.fork() == 0:\n"
        "        _block = np.ones(32 << 20)\n"  # 256 MiB, every page touched
        "        time.sleep(120)\n"
        "        os._exit(0)\n"
        "time.sleep(60)\n"
    )
    report = _graded_with(solved, tmp_path, flood)
    if limits.available().parent is None:  # the grader's count: the cell is stopped, and says why
        assert any("of memory together" in e for e in report.cell_errors), report.text()
    else:  # the kernel's: the group's memory runs out
        assert report.cell_errors, report.text()


def test_shared_memory_is_capped(solved, tmp_path):
    """Before: 4 GiB were written to the sandbox's /dev/shm (bubblewrap's /dev is an unbounded memory file system)."""
    mb = (isolation.SHM_LIMIT >> 20) + 16
    flood = f"with open('/dev/shm/flood', 'wb') as _f:\n    for _ in range({mb}):\n        _f.write(b'x' * (1 << 20))\n"
    report = _graded_with(solved, tmp_path, flood)
    assert any("No space left on device" in e for e in report.cell_errors), report.text()


def test_all_files_written_together_are_capped(solved, tmp_path):
    """Before: 16 files of 255 MiB each, 4.1 GB of the grader's disk (a limit per file, none in all)."""
    per_file = (isolation.FILE_SIZE_LIMIT >> 20) - 1
    files = isolation.WRITE_LIMIT // isolation.FILE_SIZE_LIMIT + 1
    flood = (
        "import os\n"
        f"for _n in range({files}):\n"
        "    _where = (os.getcwd(), os.environ['HOME'], os.environ['TMPDIR'])[_n % 3]\n"
        "    with open(os.path.join(_where, f'flood{_n}.bin'), 'wb') as _f:\n"
        f"        for _ in range({per_file}):\n"
        "            _f.write(b'x' * (1 << 20))\n"
    )
    report = _graded_with(solved, tmp_path, flood)
    assert any("No space left on device" in e for e in report.cell_errors), report.text()
    assert not list(tmp_path.rglob("flood*.bin"))  # none of it on the grader's disk


def test_the_number_of_files_is_capped(solved, tmp_path):
    """Before: 150,000 files were made (no cap on inodes)."""
    flood = (
        "import os, time\n"
        "os.mkdir('many')\n"
        f"for _n in range({limits.MAX_FILES + 5000}):\n"
        "    open(f'many/{_n}', 'w').close()\n"
        "time.sleep(5)\n"
    )
    report = _graded_with(solved, tmp_path, flood)
    assert any(f"more than {limits.MAX_FILES} files" in e for e in report.cell_errors), report.text()


def test_where_the_limits_come_from_is_said():
    """On a machine without delegated cgroup v2 controllers, the reason names what is missing."""
    found = limits.available()
    assert (found.parent is None) == bool(found.reason)
    if found.parent is None:
        assert "cgroup" in found.reason
