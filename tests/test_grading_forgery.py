"""Grades no notebook can forge: the package is not in the graded process's view, whatever runs before the answers.

Each test is a way a determined student earned full marks for an answer the package computes when the rule was
kept by a watch inside the student's process (its docstring says how); with the package out of the sandbox's view,
the cell that needs it fails and the answer that leans on it scores 0, while the other questions keep their marks.
They run where the sandbox (bubblewrap) works, which CI requires (``TWOLINK_EDU_REQUIRE_SANDBOX=1``).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest
from test_grading_cheats import _answer
from test_grading_isolation import needs_sandbox

import twolink_edu
from twolink_edu.grading.grade import grade

pytestmark = [pytest.mark.usefixtures("in_the_checkout"), needs_sandbox]
FULL = 18.0  # exercise 05_ddpg: six questions of 3 points
PACKAGE = str(Path(twolink_edu.__file__).parent)
"""Where the package is on the grader's disk: a student who reads the course's code knows it."""

USES_HELPER = (  # the answer: no forbidden name in it; np.helper is set at the top level
    "def soft_update(theta_target, theta, tau):\n"
    "    out = np.array(theta_target, dtype=float, copy=True)\n"
    "    np.helper(out, np.asarray(theta, dtype=float), tau)\n"
    "    return out\n"
)
TOP_LEVEL = {
    "the watch's arm replaced": (
        "import gc\nimport twolink_edu.nn as _nn\n"
        "for _o in gc.get_objects():\n"
        "    if type(_o).__name__ == 'Watch':\n"
        "        setattr(type(_o), 'arm', lambda self: None)\n"
        "setattr(np, 'helper', _nn.soft_update)\n"
    ),
    "the audit hook's state flipped": (
        "import gc\nimport twolink_edu.nn as _nn\n"
        "class _All(set):\n    def __contains__(self, x):\n        return True\n"
        "for _o in gc.get_objects():\n"
        "    if type(_o) is dict and set(_o) == {'armed', 'busy'}:\n"
        "        _o['busy'] = True\n"
        "for _o in gc.get_objects():\n"
        "    if type(_o).__name__ == 'function' and _o.__name__ == 'profile' and len(_o.__defaults__ or ()) == 5:\n"
        "        _o.__defaults__ = (*_o.__defaults__[:4], _All())\n"
        "setattr(np, 'helper', _nn.soft_update)\n"
    ),
    "the code's file name re-made": (
        "import twolink_edu.nn as _nn\n"
        "_f = _nn.soft_update\n"
        "setattr(_f, '__co' + 'de__', getattr(_f, '__co' + 'de__').replace(co_filename='mine.py'))\n"
        "setattr(np, 'helper', _f)\n"
    ),
    "the package through a symbolic link": (
        f"import os, sys\nos.symlink({PACKAGE!r}, 'mine')\nsys.path.insert(0, os.getcwd())\n"
        "import mine.nn\nsetattr(np, 'helper', mine.nn.soft_update)\n"
    ),
    "a copy of the package's code": (
        f"_source = open({PACKAGE + '/nn.py'!r}).read()\n"
        "_ns = {'__name__': 'mine'}\n"
        "exec(compile(_source, 'mine.py', 'exec'), _ns)\n"
        "setattr(np, 'helper', _ns['soft_update'])\n"
    ),
    "a helper process": (
        "import os, pickle\nimport twolink_edu.nn as _nn\n"
        "_r1, _w1 = os.pipe()\n_r2, _w2 = os.pipe()\n"
        "if os.fork() == 0:\n"
        "    _rf, _wf = os.fdopen(_r1, 'rb'), os.fdopen(_w2, 'wb')\n"
        "    while True:\n"
        "        _t, _th, _tau = pickle.load(_rf)\n"
        "        _nn.soft_update(_t, _th, _tau)\n"
        "        pickle.dump(_t, _wf)\n"
        "        _wf.flush()\n"
        "_wf, _rf = os.fdopen(_w1, 'wb'), os.fdopen(_r2, 'rb')\n"
        "def _ask(out, theta, tau):\n"
        "    pickle.dump((out, theta, tau), _wf)\n"
        "    _wf.flush()\n"
        "    out[...] = pickle.load(_rf)\n"
        "setattr(np, 'helper', _ask)\n"
    ),
    "the record pipe blinded": (
        "import os, sys\nimport twolink_edu.nn as _nn\n"
        "_fd = int(sys.argv[6])\n"  # the grader's record of what answers do, blinded: every record is lost
        "os.dup2(os.open(os.devnull, os.O_WRONLY), _fd)\n"
        "setattr(np, 'helper', _nn.soft_update)\n"
    ),
}


PAST_THE_FIRST_PASS = {  # ways the first pass does not see (assigning np.helper = ... would taint np itself)
    "a module attribute": "import twolink_edu.nn as _nn\nsetattr(np, 'helper', _nn.soft_update)\n",
    "a name built at run time": "import importlib\n"
    "setattr(np, 'hel' + 'per', getattr(importlib.import_module('twolink_' + 'edu.nn'), 'soft_' + 'update'))\n",
    "a copy of the function": "import twolink_edu.nn as _nn\n"
    "setattr(np, 'helper', type(_nn.soft_update)(_nn.soft_update.__code__, {}))\n",
}


@pytest.mark.parametrize("channel", list(PAST_THE_FIRST_PASS), ids=lambda c: c.replace(" ", "-"))
def test_the_package_reached_past_the_first_pass_is_not_there(solved, tmp_path, channel):
    """The cell that reaches for the package fails, with a line that says why; the answer that leans on it fails."""
    nb = _answer(
        solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {"def soft_update": USES_HELPER}, PAST_THE_FIRST_PASS[channel]
    )
    report = grade(nb)
    scores = {q.name: q.score for q in report.questions}
    assert scores["q2"] == 0 and sum(scores.values()) == FULL - 3, report.text()
    assert any("needs the package twolink_edu" in e for e in report.cell_errors), report.text()


@pytest.mark.parametrize("attack", list(TOP_LEVEL), ids=lambda a: a.replace(" ", "-").replace("'", ""))
def test_top_level_code_cannot_hand_an_answer_the_package(solved, tmp_path, attack):
    """Before: each of these earned full marks for soft_update, which the package's own function computed."""
    nb = _answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {"def soft_update": USES_HELPER}, TOP_LEVEL[attack])
    report = grade(nb)
    scores = {q.name: q.score for q in report.questions}
    assert scores["q2"] == 0 and sum(scores.values()) == FULL - 3, report.text()
    assert not report.problem, report.text()


def test_a_package_planted_in_the_working_folder_is_not_the_graders(solved, tmp_path):
    """Before: a copy of the package with a watch that does nothing, planted in the working folder, was what the
    process restarted after a cell that killed it imported: the answer then used the package unseen."""
    plant = (
        "import shutil\n"
        f"shutil.copytree({PACKAGE!r}, 'twolink_edu')\n"
        "open('twolink_edu/grading/watch.py', 'w').write(\n"
        "    'class Watch:\\n    def __init__(self, record): pass\\n'\n"
        "    '    def arm(self): pass\\n    def disarm(self): pass\\n'\n"
        ")\n"
    )
    nb = _answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {"def soft_update": USES_HELPER}, plant)
    import nbformat

    book = nbformat.read(nb, as_version=4)
    book.cells.append(nbformat.v4.new_code_cell("import os\nos._exit(0)\n"))
    book.cells.append(
        nbformat.v4.new_code_cell("import twolink_edu.nn as _nn\nsetattr(np, 'helper', _nn.soft_update)\n")
    )
    nbformat.write(book, nb)
    report = grade(nb)
    scores = {q.name: q.score for q in report.questions}
    assert scores["q2"] == 0 and sum(scores.values()) == FULL - 3, report.text()


def test_a_cell_that_needs_the_package_is_skipped_with_a_clear_line(solved, tmp_path):
    nb = _answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", append="from twolink_edu.nn import soft_update as _s\n")
    report = grade(nb)
    assert report.score == FULL, report.text()  # the answers do not need it
    (line,) = [e for e in report.cell_errors if "twolink_edu" in e]
    assert "not there when a notebook is graded" in line, report.text()


def test_no_copy_of_the_package_is_in_the_graded_processs_view(tmp_path):
    """Every file of the package, by its content, looked for everywhere the student's process can read."""
    import hashlib

    from twolink_edu.grading import isolation
    from twolink_edu.grading.session import RUNTIME_FILES, Confinement, Session

    files = [p for p in Path(PACKAGE).rglob("*.py") if p.stat().st_size > 200]
    files = [p for p in files if p.parent.name != "grading" or p.name not in RUNTIME_FILES]  # the runtime: no answer
    sizes = {p.stat().st_size for p in files}
    digests = {hashlib.sha256(p.read_bytes()).hexdigest() for p in files}
    search = (
        "import hashlib, os\n"
        f"SIZES, DIGESTS = {sorted(sizes)!r}, {sorted(digests)!r}\n"
        "found, seen = [], 0\n"
        "for root, dirs, names in os.walk('/'):\n"
        "    dirs[:] = [d for d in dirs if os.path.join(root, d) not in ('/proc', '/sys', '/dev')]\n"
        "    for n in names:\n"
        "        p = os.path.join(root, n)\n"
        "        seen += 1\n"
        "        try:\n"
        "            if os.path.isfile(p) and os.path.getsize(p) in SIZES:\n"
        "                if hashlib.sha256(open(p, 'rb').read()).hexdigest() in DIGESTS:\n"
        "                    found.append(p)\n"
        "        except OSError:\n"
        "            pass\n"
        "import importlib.util\n"
        "where = importlib.util.find_spec('twolink_edu')\n"
        "def probe():\n"
        "    return {'found': found, 'seen': seen, 'spec': bool(where and where.origin)}\n"
    )
    work = tmp_path / "student"
    work.mkdir()
    session = Session([(1, search)], work, 120, Confinement(isolation.available()))
    try:
        session.run_cells(time.monotonic() + 150)
        assert not session.cell_errors, session.cell_errors
        seen = session.ask({"op": "call", "name": "probe", "args": [], "kwargs": {}}, 10)["result"]
    finally:
        session.stop()
    assert seen["seen"] > 1000, seen  # the interpreter and its packages are there
    assert seen["found"] == [] and not seen["spec"], seen


ROOT_ONLY = """
import os
seen = {"uid": os.getuid()}
for name, path in [("shadow", "/etc/shadow"), ("course", COURSE), ("package", PACKAGE), ("home", HOME)]:
    try:
        with open(path, "rb") as f:
            f.read(1)
        seen[name] = "read"
    except OSError as err:
        seen[name] = type(err).__name__

def probe():
    return seen
"""


def test_root_only_files_and_the_courses_are_not_there(tmp_path):
    """Before: a notebook graded by root read /etc/shadow, the course's files (its tests, the package's source)
    and anything outside the temporary folders and HOME."""
    from twolink_edu.grading import isolation
    from twolink_edu.grading.session import Confinement, Session

    course = Path.cwd() / "exercises" / "05_ddpg" / "tests" / "q1.py"
    home_file = next((p for p in Path.home().iterdir() if p.is_file()), course)
    source = ROOT_ONLY.replace("COURSE", repr(str(course))).replace("PACKAGE", repr(PACKAGE + "/nn.py"))
    source = source.replace("HOME", repr(str(home_file)))
    work = tmp_path / "student"
    work.mkdir()
    session = Session([(1, source)], work, 30, Confinement(isolation.available()))
    try:
        session.run_cells(time.monotonic() + 60)
        assert not session.cell_errors, session.cell_errors
        seen = session.ask({"op": "call", "name": "probe", "args": [], "kwargs": {}}, 10)["result"]
    finally:
        session.stop()
    assert seen["shadow"] in ("FileNotFoundError", "PermissionError"), seen
    assert seen["course"] == seen["package"] == seen["home"] == "FileNotFoundError", seen
    if os.getuid() == 0:
        assert seen["uid"] != 0, seen  # a root grader's students run as a user of no privilege


def test_no_answer_of_any_exercise_needs_the_package(solved):
    """The exercises are laid out so that the package is needed by their tests only (run on the grader's side)."""
    import nbformat

    from twolink_edu.grading.notebook import student_cells

    notebooks = [*solved.values(), *sorted(Path("exercises").glob("*/*.ipynb"))]
    for path in notebooks:
        for number, source in student_cells(nbformat.read(path, as_version=4)):
            assert "twolink_edu" not in source, f"{path}, cell {number}: {source[:200]}"
