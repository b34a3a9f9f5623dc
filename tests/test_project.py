"""The repository itself: committed notebooks are clean, and pip and conda install the same things."""

import json
import re
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted(p for d in ("book", "exercises", "solutions") for p in (ROOT / d).glob("**/*.ipynb"))


def test_there_are_notebooks():
    assert len(list((ROOT / "book").glob("*.ipynb"))) >= 3


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: str(p.relative_to(ROOT)))
def test_notebook_is_committed_clean(path):
    nb = json.loads(path.read_text())
    assert nb["metadata"]["kernelspec"]["name"] == "python3"
    for k, cell in enumerate(nb["cells"]):
        if cell["cell_type"] == "code":
            assert cell["outputs"] == [], f"{path.name} cell {k} holds outputs: clear them before committing"
            assert cell["execution_count"] is None, f"{path.name} cell {k} has an execution count"


def _requirement(text: str) -> tuple[str, str]:
    """``(name, version spec)`` of a requirement, the name normalised as PyPI does."""
    m = re.match(r"^([A-Za-z0-9_.\-]+)\s*(.*)$", text.strip())
    return m.group(1).lower().replace("_", "-"), m.group(2).replace(" ", "")


CONDA_ALIASES = {"pytorch": "torch", "ray-core": "ray"}  # conda-forge package name -> PyPI name
CONDA_ONLY = {"python", "pip"}


def _environment_yml_requirements() -> set[tuple[str, str]]:
    found, in_deps = set(), False
    for line in (ROOT / "environment.yml").read_text().splitlines():
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        if not line.startswith(" "):
            in_deps = line.startswith("dependencies:")
            continue
        item = line.strip().removeprefix("- ").strip()
        if in_deps and item != "pip:" and not item.startswith("-"):  # "--no-deps -e ." installs the project
            name, spec = _requirement(item.replace("=", "==", 1) if re.match(r"^[\w.-]+=[\d]", item) else item)
            if name not in CONDA_ONLY:
                found.add((CONDA_ALIASES.get(name, name), spec))
    return found


def test_pyproject_and_environment_yml_list_the_same_dependencies():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    pip_reqs = {_requirement(r) for r in project["dependencies"]}
    for extra in project["optional-dependencies"].values():
        pip_reqs |= {_requirement(r) for r in extra}
    conda_reqs = _environment_yml_requirements()
    assert pip_reqs == conda_reqs, (
        f"only in pyproject.toml: {sorted(pip_reqs - conda_reqs)}; "
        f"only in environment.yml: {sorted(conda_reqs - pip_reqs)}"
    )


def test_environment_yml_says_which_extras_it_carries():
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    header = "".join(line for line in (ROOT / "environment.yml").read_text().splitlines() if line.startswith("#"))
    missing = [name for name in extras if not re.search(rf"\b{name}\b", header)]
    assert not missing, f"environment.yml carries these extras but its header does not say so: {missing}"


def _readers_text() -> dict[str, str]:
    """What a reader sees: the README and every markdown cell of the book and the exercises."""
    texts = {"README.md": (ROOT / "README.md").read_text()}
    for path in NOTEBOOKS:
        cells = json.loads(path.read_text())["cells"]
        texts[str(path.relative_to(ROOT))] = "\n".join(
            "".join(c["source"]) for c in cells if c["cell_type"] == "markdown"
        )
    return texts


INTERNAL = re.compile(
    r"BOOK\.md|SPEC\.md|STYLE\.md|DEVELOPERS\.md|\bissues?\b|\bsessions?\b(?! of (its|their) own)|shared/design",
    re.IGNORECASE,
)


def test_readers_are_not_told_about_internal_notes():
    found = {name: sorted(set(INTERNAL.findall(text))) for name, text in _readers_text().items()}
    assert not {k: v for k, v in found.items() if v}, "speak to readers, not of the project's internal notes"


def test_install_instructions_agree_with_the_project():
    python = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["requires-python"].removeprefix(">=")
    torch = re.search(r"torch==([\d.]+)", (ROOT / ".ci" / "run").read_text()).group(1)
    for name, text in _readers_text().items():
        for version in re.findall(r"Python ≥ ?([\d.]+)|Python ([\d.]+) or newer", text):
            assert python in version, f"{name} says Python {version}, the project needs {python}"
        for pin in re.findall(r"torch==([\d.]+)", text):
            assert pin == torch, f"{name} pins torch {pin}, CI installs {torch}"


def test_the_longest_files_are_collected_first_and_each_notebook_stays_whole():
    """`pytest` hands out whole files, longest first (their ``slow(seconds=N)`` marks), so none is left for the end."""
    import subprocess
    import sys

    picked = ["tests/test_kinematics.py", "book/00_how_to_read.ipynb", "tests/test_site.py", "tests/test_readme.py"]
    out = subprocess.run(
        [sys.executable, "-m", "pytest", "--collect-only", "-q", "-n", "0", *picked],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    files = [line.split("::", 1)[0] for line in out.stdout.splitlines() if "::" in line]
    order = list(dict.fromkeys(files))
    assert order[:2] == ["tests/test_readme.py", "tests/test_site.py"], order
    assert set(order[2:]) == {"tests/test_kinematics.py", "book/00_how_to_read.ipynb"}, order
    assert len(order) == len([i for i, f in enumerate(files) if i == 0 or f != files[i - 1]]), "a file was split"
    addopts = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]["addopts"]
    assert "--dist loadfile" in addopts and "--no-loadscope-reorder" in addopts, addopts


def _default_test_limit() -> float:
    return float(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]["timeout"])


def _seconds(node, constants: dict[str, float]) -> float | None:
    """The value of a limit written as a number, a module constant, or a multiple of one (None if it is neither)."""
    import ast

    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
        return float(node.value)
    if isinstance(node, ast.Name):
        return constants.get(node.id)
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Mult):
        left, right = _seconds(node.left, constants), _seconds(node.right, constants)
        return None if left is None or right is None else left * right
    return None


def _test_limit(decorators, constants: dict[str, float]) -> float | None:
    import ast

    for d in decorators:
        for call in [c for c in ast.walk(d) if isinstance(c, ast.Call)]:
            if isinstance(call.func, ast.Attribute) and call.func.attr == "timeout" and call.args:
                return _seconds(call.args[0], constants)
    return None


def test_every_inner_limit_fits_inside_its_tests_limit():
    """A command a test runs with its own limit must be stopped by that limit, with its message, before pytest-timeout
    stops the test: on a loaded machine the reverse hides which command was slow (a limit of 900 s inside 600 s)."""
    import ast

    default = _default_test_limit()
    constants = {"COMMAND_SECONDS": 900.0}  # tests/newcomer.py
    problems = []
    for path in sorted((ROOT / "tests").glob("test_*.py")):
        tree = ast.parse(path.read_text())
        for node in tree.body:
            if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
                value = _seconds(node.value, constants)
                if value is not None:
                    constants[node.targets[0].id] = value
        module_limit = next(
            (_test_limit([n.value], constants) for n in tree.body
             if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "pytestmark"),
            None,
        )  # fmt: skip
        for fn in [n for n in tree.body if isinstance(n, ast.FunctionDef)]:
            limit = _test_limit(fn.decorator_list, constants) or module_limit or default
            calls = [c for c in ast.walk(fn) if isinstance(c, ast.Call)]
            inner = [_seconds(k.value, constants) for c in calls for k in c.keywords if k.arg == "timeout"]
            inner += [constants["COMMAND_SECONDS"] for c in calls if getattr(c.func, "id", "") == "run_in"]
            names = [a.arg for a in fn.args.args][-len(fn.args.defaults) or len(fn.args.args) :]
            inner += [_seconds(d, constants) for n, d in zip(names, fn.args.defaults, strict=False) if n == "timeout"]
            worst = max([s for s in inner if s is not None], default=0.0)
            if worst >= limit:
                problems.append(
                    f"{path.name}::{fn.name}: an inner limit of {worst:.0f} s in a test limit of {limit:.0f} s"
                )
    assert not problems, problems
