"""Limits per notebook, not per process: memory, processes, disk, files and shared memory of the whole sandbox.

Each test is a flood that went through before (its docstring says how much); now the cell that floods fails or is
stopped, and the answers keep their marks.  Where the kernel's control groups (cgroup v2 with memory and pids
delegated) are not available -- as on a machine whose cgroups are v1 -- the grader's own count holds instead
(:mod:`twolink_edu.grading.limits`): these tests run either way.
"""

from __future__ import annotations

import json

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


# --- the grader's own time and memory -------------------------------------------------------------
def test_a_reply_too_large_to_hold_is_refused_before_the_grader_holds_it(solved, tmp_path):
    """Before: a reply of 24 MiB per call took the grader to 1.1-1.9 GB (every number a Python object)."""
    huge = "def bellman_target(r, terminated, q_next, gamma=0.9):\n    return np.zeros(3_000_000)\n"
    report = grade(_answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {"def bellman_target": huge}))
    q1 = next(q for q in report.questions if q.name == "q1")
    assert q1.score == 0 and "more than an answer can hold" in " ".join(q1.failures), report.text()
    assert report.score == FULL - 3, report.text()


def test_a_forged_line_past_the_cap_stops_its_cell_at_once(solved, tmp_path):
    """Before: the grader read up to 64 MiB of a line that never ended, copying its buffer at every read."""
    from twolink_edu.grading import wire

    forge = f"import os, sys\nos.write(int(sys.argv[2]), b'x' * {wire.MAX_BYTES + (4 << 20)})\n"
    report = _graded_with(solved, tmp_path, forge)
    assert any(f"more than {wire.MAX_BYTES >> 20} MiB in one reply" in e for e in report.cell_errors), report.text()


def test_arrays_cross_exactly_and_in_time_proportional_to_their_size():
    import time

    import numpy as np

    from twolink_edu.grading import wire

    rng = np.random.default_rng(0)
    values = [
        np.array([0.1, np.nan, np.inf, -np.inf, -0.0]),
        rng.normal(size=(3, 4)).astype(np.float32),
        np.array([[True, False]]),
        np.arange(-5, 5, dtype=np.int64),
        np.zeros((0, 3)),
        np.float64(1.75e-6),
    ]
    for v in values:
        back = wire.decode(wire.encode(v))
        assert type(back) is type(v) and back.dtype == v.dtype and back.shape == v.shape
        assert np.array_equal(back, v, equal_nan=True)
    big = rng.normal(size=1_000_000)  # 8 MB of numbers: 10.7 MB on the wire, under the cap
    start = time.perf_counter()
    assert np.array_equal(wire.decode(wire.encode(big)), big)
    assert time.perf_counter() - start < 5  # a tenth of a second on a quiet machine
    with pytest.raises(wire.WireError, match="larger than"):
        wire.decode(b"[" + b"0," * (wire.MAX_BYTES // 2) + b"0]")
    forged = {"$array": {"dtype": "float64", "shape": [10**12], "bytes": "AAAA"}}  # a shape its data do not fill
    with pytest.raises(wire.WireError, match="does not match"):
        wire.decode(json.dumps(forged))


def test_restarts_and_replays_keep_to_the_notebooks_time(tmp_path):
    """Before: the restart after a call that hung replayed every cell whatever time was left (a grading with
    --timeout 100 took 139-145 s)."""
    import time

    from twolink_edu.grading.session import Session

    cells = [(1, "import time\ntime.sleep(6)\n"), (2, "def hang():\n    while True:\n        pass\n")]
    session = Session(cells, tmp_path, 30)
    try:
        session.run_cells(time.monotonic() + 60)
        session.deadline = time.monotonic() + 3  # 3 s of the notebook's time left
        start = time.monotonic()
        with pytest.raises(BaseException):  # noqa: B017  (hung; the time is up while the process restarts)
            session.ask({"op": "call", "name": "hang", "args": [], "kwargs": {}}, 2)
        assert time.monotonic() - start < 3 + 2  # the restart stopped at the limit; the replay alone takes 6 s
    finally:
        session.stop()
