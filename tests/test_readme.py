"""Every command the README shows runs, as written, on a fresh copy of the checkout in a fresh venv.

The commands are read from the README's ``bash`` blocks, so a command added there is tried here.
Five kinds need a rule, each stated in the README: the venv step (``python3 -m venv .venv && ...``)
is run as written in a folder of its own and checked to make and activate a venv, while the other
commands run in a venv the test makes, which sees this environment's packages so that nothing is
downloaded; the test command (``pytest``) is the one CI runs, so it is checked to be CI's command
rather than run inside itself; ``jupyter lab DIR``
starts a server, which must answer and list ``DIR``, and is then stopped; a command marked
"full scale" runs with ``--seeds 1 --episodes 3``, and one marked "full edition" with ``--quick``,
as the README says they can. The web edition's command is the one of these run elsewhere: the
site test (``test_site.py``) runs it as written, with ``--quick`` (and ``--pdf``, the README's second form of
it), and then checks every page it built and the PDF, so it is checked here to be that test's command rather than
built a second time.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import time
import urllib.request
from pathlib import Path

import pytest
from newcomer import COMMAND_SECONDS, ROOT, make_venv, run_in, venv_env
from test_site import BUILD as SITE_BUILD

FULL_SCALE_MARK = "full scale"
SMALL_BUDGET = "--seeds 1 --episodes 3"
FULL_EDITION_MARK = "full edition"
README = (ROOT / "README.md").read_text()
pytestmark = pytest.mark.timeout(4 * COMMAND_SECONDS)  # an install, then every command, each within its own limit


def readme_commands(text: str = README) -> list[tuple[str, str]]:
    """``(command, comment)`` of each line of the ``bash`` blocks of ``text``, in order."""
    commands = []
    for block in re.findall(r"```bash\n(.*?)```", text, flags=re.S):
        for line in block.splitlines():
            command, _, comment = line.partition(" #")
            if line.lstrip().startswith("#"):
                continue
            if command.strip():
                commands.append((command.strip(), comment.strip()))
    return commands


VENV_STEP = "python3 -m venv .venv && . .venv/bin/activate"


def test_the_readme_shows_a_venv_then_the_four_quick_start_commands():
    quick = re.search(r"## Quick start\n(.*?)\n## ", README, flags=re.S).group(1)
    first = [c for c, _ in readme_commands(quick)]
    assert len(first) == 5 and first[0] == VENV_STEP, first
    assert first[1].startswith("pip install torch") and "download.pytorch.org/whl/cpu" in first[1], first
    assert first[2] == "pytest" and first[3] == "jupyter lab book/", first
    assert first[4].startswith("twolink-edu reproduce"), first


def test_the_venv_step_makes_and_activates_a_venv(tmp_path):
    out = subprocess.run(
        ["bash", "-c", f'{VENV_STEP} && python -c "import sys; print(sys.prefix)"'],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=COMMAND_SECONDS,
    )
    assert out.returncode == 0, out.stderr
    assert Path(out.stdout.strip()) == (tmp_path / ".venv").resolve()


def test_the_readme_test_command_is_the_one_ci_runs():
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert ci[-1].strip() == "python3 -m pytest", "CI must end by running the README's test command, `pytest`"
    assert ("pytest", readme_commands()[2][1]) == readme_commands()[2]


@pytest.fixture(scope="module")
def newcomer(fresh_checkout, tmp_path_factory):
    """The fresh copy and a fresh venv in which the README's install command has been run, as written."""
    venv = make_venv(tmp_path_factory.mktemp("venv") / "venv")
    assert readme_commands()[0][0] == VENV_STEP  # made by make_venv above, and tried on its own (see above)
    install = readme_commands()[1][0]
    out = _shell(install, fresh_checkout, venv)
    assert out.returncode == 0, f"`{install}` failed:\n{out.stdout[-3000:]}"
    where = _shell('python -c "import twolink_edu; print(twolink_edu.__file__)"', fresh_checkout, venv)
    assert str(fresh_checkout) in where.stdout, f"the venv imports twolink_edu from {where.stdout}"
    return fresh_checkout, venv


def _shell(command: str, cwd: Path, venv: Path, timeout: float = COMMAND_SECONDS) -> subprocess.CompletedProcess:
    return run_in(venv, ["bash", "-c", command], cwd, timeout)


def _jupyter_lab_answers(command: str, cwd: Path, venv: Path, folder: str) -> None:
    runtime, config = cwd.parent / "jupyter-runtime", cwd.parent / "jupyter-config"
    config.mkdir(exist_ok=True)
    if hasattr(os, "geteuid") and os.geteuid() == 0:  # CI machines run as root, which Jupyter refuses by default
        (config / "jupyter_server_config.json").write_text(json.dumps({"ServerApp": {"allow_root": True}}))
    env = venv_env(venv, JUPYTER_RUNTIME_DIR=str(runtime), JUPYTER_CONFIG_DIR=str(config))
    server = subprocess.Popen(
        ["bash", "-c", f"exec {command}"],  # as written; BROWSER=true stands in for the browser it opens
        cwd=cwd,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        deadline, info = time.monotonic() + 120, None
        while info is None:
            assert server.poll() is None, f"`{command}` exited with {server.returncode}"
            assert time.monotonic() < deadline, f"`{command}` did not start a server within 120 s"
            found = sorted(runtime.glob("jpserver-*.json"))
            info = json.loads(found[0].read_text()) if found else None
            time.sleep(0.5)
        token = info["token"]
        with urllib.request.urlopen(f"{info['url']}lab?token={token}", timeout=30) as page:
            assert page.status == 200
        with urllib.request.urlopen(f"{info['url']}api/contents/?token={token}", timeout=30) as listing:
            names = {item["name"] for item in json.loads(listing.read())["content"]}
        expected = {p.name for p in (cwd / folder).iterdir() if not p.name.startswith(".")}
        assert names and names == expected, f"`{command}` serves {sorted(names)}, not {folder}/"
    finally:
        if server.poll() is None:
            os.killpg(server.pid, signal.SIGTERM)
            try:
                server.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(server.pid, signal.SIGKILL)
                server.wait()


@pytest.mark.slow(seconds=330)
@pytest.mark.usefixtures("checks_the_environment")
def test_every_readme_command_runs_as_written(newcomer):
    checkout, venv = newcomer
    ran = []
    for command, comment in readme_commands()[2:]:
        if command == "pytest":
            continue  # the test command: CI runs it (see the test above)
        if command.startswith("twolink-edu book build"):
            # the site test runs it as written, with --quick, and checks its pages (see the docstring); it runs it
            # with --pdf, which builds the same site and prints it, and checks the PDF too
            assert f"{command} --quick" in {SITE_BUILD, SITE_BUILD.replace(" --pdf", "")}, (command, SITE_BUILD)
            assert FULL_EDITION_MARK in comment, command
            continue
        if command.startswith("jupyter lab "):
            folder = command.split()[-1].strip("/")
            _jupyter_lab_answers(command, checkout, venv, folder)
            ran.append(command)
            continue
        if FULL_SCALE_MARK in comment:
            command = f"{command} {SMALL_BUDGET}"
        elif FULL_EDITION_MARK in comment:
            command = f"{command} --quick"
        out = _shell(command, checkout, venv)
        assert out.returncode == 0, (
            f"`{command}` exited with {out.returncode}:\n{out.stdout[-2000:]}{out.stderr[-3000:]}"
        )
        ran.append(command)
    assert any(c.startswith("twolink-edu reproduce --quick") for c in ran), ran
    assert (checkout / "figures" / "quick" / "fig6.png").is_file() and (checkout / "figures" / "fig7.png").is_file()
