"""The package as a user installs it from a wheel, used outside any checkout.

It carries what it needs at run time (the committed runs, as package data), never writes into
its own install, and says clearly when a command needs a course checkout.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest
from newcomer import COMMAND_SECONDS, ROOT, bin_dir, make_venv, run_in, venv_env

pytestmark = pytest.mark.timeout(3 * COMMAND_SECONDS)  # a wheel built and installed, each within its own limit


@pytest.fixture(scope="module")
def installed(fresh_checkout, tmp_path_factory):
    """A wheel built from a fresh copy of the checkout, installed into a fresh venv; and an empty folder elsewhere."""
    wheels = tmp_path_factory.mktemp("wheels")
    built = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(wheels), str(fresh_checkout)],
        capture_output=True,
        text=True,
        timeout=COMMAND_SECONDS,
    )
    assert built.returncode == 0, built.stdout[-2000:] + built.stderr[-2000:]
    (wheel,) = wheels.glob("twolink_edu-*.whl")
    venv = make_venv(tmp_path_factory.mktemp("venv") / "venv")
    pip = subprocess.run(
        [str(bin_dir(venv) / "python"), "-m", "pip", "install", "--no-deps", "-q", str(wheel)],
        capture_output=True,
        text=True,
        env=venv_env(venv),
        timeout=COMMAND_SECONDS,
    )
    assert pip.returncode == 0, pip.stderr[-2000:]
    elsewhere = tmp_path_factory.mktemp("elsewhere")
    return wheel, venv, elsewhere


def _run(venv: Path, cwd: Path, *args: str, timeout: float = COMMAND_SECONDS) -> subprocess.CompletedProcess:
    return run_in(venv, [str(bin_dir(venv) / "twolink-edu"), *args], cwd, timeout)


def _package_dir(venv: Path, cwd: Path) -> Path:
    out = subprocess.run(
        [
            str(bin_dir(venv) / "python"),
            "-c",
            "import twolink_edu, pathlib; print(pathlib.Path(twolink_edu.__file__).parent)",
        ],
        cwd=cwd,
        env=venv_env(venv),
        capture_output=True,
        text=True,
        check=True,
    )
    return Path(out.stdout.strip())


def _snapshot(folder: Path) -> dict[str, int]:
    return {str(p.relative_to(folder)): p.stat().st_mtime_ns for p in folder.rglob("*") if "__pycache__" not in p.parts}


def test_the_wheel_carries_the_committed_runs(installed):
    wheel, _, _ = installed
    names = zipfile.ZipFile(wheel).namelist()
    shipped = sorted(p.name for p in (ROOT / "twolink_edu" / "results").iterdir() if p.suffix in (".json", ".npz"))
    assert {"sampled.json", "timing.json", "wallclock.json"} <= set(shipped)  # the records the verdicts read
    assert sorted(n.split("/")[-1] for n in names if n.startswith("twolink_edu/results/")) == shipped


def test_the_installed_package_works_outside_the_checkout(installed):
    _, venv, elsewhere = installed
    package = _package_dir(venv, elsewhere)
    assert str(venv) in str(package) and str(ROOT) not in str(package), package
    before = _snapshot(package)

    assert _run(venv, elsewhere, "--version").stdout.startswith("twolink-edu ")
    out = _run(venv, elsewhere, "evaluate", "--episodes", "3")
    assert out.returncode == 0 and "success 100.0%" in out.stdout, out.stderr
    out = _run(venv, elsewhere, "evaluate", "--env", "twolink_edu/Reach3DPhysics-v0", "--episodes", "2")
    assert out.returncode == 0 and "success 100.0%" in out.stdout, out.stderr  # the spatial arm, in MuJoCo

    start = time.perf_counter()
    out = _run(venv, elsewhere, "reproduce", "all", "--resume", "--no-progress")
    seconds = time.perf_counter() - start
    assert out.returncode == 0, out.stderr[-2000:]
    assert seconds < 120, f"drawing from the shipped runs took {seconds:.0f} s: did it train?"
    assert (elsewhere / "figures" / "fig6.png").is_file() and (elsewhere / "figures" / "fig7.png").is_file()
    assert sorted(p.name for p in elsewhere.iterdir()) == ["figures"]  # no results folder: nothing was trained
    out = _run(venv, elsewhere, "reproduce", "fig7_3d", "--no-progress")  # the spatial arm's, from its shipped runs
    assert out.returncode == 0 and (elsewhere / "figures" / "fig7_3d.png").is_file(), out.stderr[-2000:]
    assert sorted(p.name for p in elsewhere.iterdir()) == ["figures"]
    assert _snapshot(package) == before, "a command wrote into the installed package"

    out = _run(venv, elsewhere, "reproduce", "fig6", "--seeds", "6", "--no-progress")
    assert out.returncode == 2 and "--results DIR" in out.stderr, out.stderr


def test_grading_and_exercises_outside_the_checkout(installed):
    _, venv, elsewhere = installed
    course = elsewhere / "course"
    shutil.copytree(ROOT / "exercises" / "01_two_link_arm", course / "01_two_link_arm")
    out = _run(venv, course, "grade", "01_two_link_arm/01_two_link_arm.ipynb", "--quiet")
    assert out.returncode == 0 and "Total: 0 /" in out.stdout, out.stdout + out.stderr
    for args in (["exercises", "--check"], ["exercises"]):
        out = _run(venv, elsewhere, *args)
        assert out.returncode == 2 and "no master notebooks" in out.stderr, out.stdout + out.stderr
        assert len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert not (elsewhere / "exercises").exists() and not (_package_dir(venv, elsewhere).parent / "exercises").exists()


def test_the_wheel_carries_the_student_exercises_and_puts_them_into_a_course_folder(installed):
    """``twolink-edu exercises --into DIR`` from the wheel alone: every exercise's notebook and public tests, as the
    checkout's ``exercises/`` holds them, never a master (the hidden tests); and the notebook grades there."""
    from twolink_edu.files import made_files

    wheel, venv, elsewhere = installed
    names = zipfile.ZipFile(wheel).namelist()
    assert not [n for n in names if "solutions" in n]
    package = _package_dir(venv, elsewhere)
    before = _snapshot(package)
    out = _run(venv, elsewhere, "exercises", "--into", "my-course")
    assert out.returncode == 0 and "wrote 10 exercises into my-course/" in out.stdout, out.stdout + out.stderr
    course = elsewhere / "my-course"
    made = {p.relative_to(course).as_posix() for p in course.rglob("*") if p.is_file() and p.name != ".twolink-edu"}
    ours = {f"{d.name}/{rel}" for d in (ROOT / "exercises").iterdir() if d.is_dir() for rel in made_files(d)}
    assert made == ours and all((course / f).read_bytes() == (ROOT / "exercises" / f).read_bytes() for f in made)
    out = _run(venv, course, "grade", "05_ddpg/05_ddpg.ipynb", "--quiet")
    assert out.returncode == 0 and "Total: 0 /" in out.stdout, out.stdout + out.stderr  # its tests beside it
    assert _snapshot(package) == before, "a command wrote into the installed package"


def test_the_wheel_lists_every_folder_of_the_package():
    """pyproject.toml names the packages one by one (the exercises are mapped from exercises/): none left out."""
    import tomllib

    from setuptools import find_packages

    listed = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    assert sorted(listed) == sorted([*find_packages(str(ROOT), include=["twolink_edu*"]), "twolink_edu.exercises"])
