"""Fixtures for the tests that try the project as a newcomer would: a fresh copy of the checkout."""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

if sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
    # before any test module imports mujoco: it picks its OpenGL backend when it loads (EGL renders offscreen)
    os.environ.setdefault("MUJOCO_GL", "egl")

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def fresh_checkout(tmp_path_factory) -> Path:
    """The files a clone of this checkout holds (tracked and new, with their present content), in a new folder."""
    listed = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT,
        capture_output=True,
        check=False,
    )
    if listed.returncode != 0:
        pytest.skip("not a git checkout: the newcomer tests copy what a clone would hold")
    dest = tmp_path_factory.mktemp("clone") / "twolink-edu"
    for rel in filter(None, listed.stdout.decode().split("\0")):
        src = ROOT / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)
    return dest


@pytest.fixture(scope="session")
def solved(tmp_path_factory) -> dict[str, Path]:
    """The solved student notebook of every master (otter's autograder version), by exercise name."""
    from twolink_edu.grading import assign

    out = tmp_path_factory.mktemp("assign")
    return {m.stem: assign.assign(m, out / m.stem)["autograder"] / m.name for m in assign.masters(ROOT / "solutions")}


@pytest.fixture
def in_the_checkout(monkeypatch):
    """`twolink-edu grade` finds the instructor's tests under ./solutions, as an instructor runs it."""
    monkeypatch.chdir(ROOT)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Files longest first, by their ``slow(seconds=N)`` marks, then the others by their number of tests (cells).

    Under ``-n logical --dist loadfile`` each file runs whole in one process, in this order: a long file left for the
    end would keep the run going on one core while the others wait.
    """
    seconds: dict[str, float] = {}
    count: dict[str, int] = {}
    for item in items:
        path = item.nodeid.split("::", 1)[0]
        count[path] = count.get(path, 0) + 1
        seconds[path] = seconds.get(path, 0.0) + _marked_seconds(item.own_markers)
        module = item.getparent(pytest.Module)
        if module is not None and count[path] == 1:  # a module's own mark counts once
            seconds[path] += _marked_seconds(module.own_markers)
    order = {path: i for i, path in enumerate(count)}
    items.sort(key=lambda item: _rank(item.nodeid.split("::", 1)[0], seconds, count, order))


def _marked_seconds(markers) -> float:
    return sum(m.kwargs.get("seconds", 0.0) for m in markers if m.name == "slow")


def _rank(path: str, seconds: dict[str, float], count: dict[str, int], order: dict[str, int]) -> tuple:
    return -seconds[path], -count[path], order[path]


ENVIRONMENT_LOCK = Path(tempfile.gettempdir()) / "twolink-edu-tests-environment.lock"
"""Held by the tests that change the environment's files on purpose (a planted start-up file, a forged cache), and
shared by those whose grading checks those files, so that no check sees another test's planted file."""


@contextlib.contextmanager
def _environment_lock(mode: int):
    with ENVIRONMENT_LOCK.open("a") as f:
        fcntl.flock(f, mode)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


@pytest.fixture
def tampers_with_the_environment():
    """This test changes files of the environment the grader runs from (and puts them back): alone."""
    with _environment_lock(fcntl.LOCK_EX):
        yield


@pytest.fixture
def checks_the_environment():
    """This test's grading checks the environment's files: never while a test tampers with them."""
    with _environment_lock(fcntl.LOCK_SH):
        yield
