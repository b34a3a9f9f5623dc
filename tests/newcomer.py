"""Helpers for the tests that try the project as a newcomer would: a fresh venv, and a shell in it."""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COMMAND_SECONDS = 900
"""The most one command a newcomer types may take here, on a loaded 2-core machine (the build of the web edition,
an install): every test that runs such commands has a per-test limit of several times this (``pytest.mark.timeout``),
so that a command's own limit, with its clear message, fires first."""


def make_venv(where: Path) -> Path:
    """A new venv whose own site-packages comes first, then this environment's packages as plain paths.

    Nothing of this environment's own install of twolink-edu is active in it (the ``.pth`` files that
    make an editable install are not processed on paths added this way), so what the venv runs is
    what was installed into it; the other dependencies come from here, so no download is needed.
    """
    subprocess.run([sys.executable, "-m", "venv", str(where)], check=True)
    site = subprocess.run(
        [str(bin_dir(where) / "python"), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    ours = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    ours |= {p for p in sys.path if Path(p).name in ("site-packages", "dist-packages")}  # a venv's system packages
    (Path(site) / "outer-environment.pth").write_text("\n".join(sorted(ours)) + "\n")
    return where


def bin_dir(venv: Path) -> Path:
    return venv / ("Scripts" if os.name == "nt" else "bin")


def venv_env(venv: Path, **extra: str) -> dict[str, str]:
    """The environment of a shell in ``venv``: its bin first on PATH, headless matplotlib, no quick flag."""
    env = {k: v for k, v in os.environ.items() if k not in ("TWOLINK_EDU_QUICK", "PYTHONPATH")}
    env.update(
        PATH=f"{bin_dir(venv)}{os.pathsep}{env.get('PATH', '')}",
        VIRTUAL_ENV=str(venv),
        MPLBACKEND="Agg",
        PIP_DISABLE_PIP_VERSION_CHECK="1",
        BROWSER="true",
    )
    env.update(extra)
    return env


def run_in(venv: Path, argv: list[str], cwd: Path, timeout: float = COMMAND_SECONDS) -> subprocess.CompletedProcess:
    """Run ``argv`` in ``venv`` from ``cwd``, as a user's shell there would, capturing its output."""
    return subprocess.run(
        argv, cwd=cwd, env=venv_env(venv), capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL
    )
