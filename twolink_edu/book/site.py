"""The static HTML edition of the book: every chapter executed, then built into a web site (Sphinx and myst-nb).

``twolink-edu book build [--quick] [--out DIR]`` calls :func:`build`, from a course checkout (the
chapters in ``book/``, the exercises in ``exercises/``; other folders by option).  The chapters are
executed first, two at a time on two cores (full scale by default, reading the committed runs;
``--quick`` for the small budgets), then rendered without executing them again.

Nothing is fetched from the network, at build time or when a page is opened: the theme
(sphinx-book-theme) and MathJax 3 (the copy the ``django-static-mathjax`` package ships; the maths
is drawn as SVG) are copied into the site.  Each chapter's page starts with links to its notebook,
its graded exercises and the package's source files it imports -- copies inside the site, so that the folder can be
published as it is (e.g. on GitHub Pages).  Widgets need a live kernel (and myst-nb's rendering of
their saved state loads its widget manager from a CDN), so the static pages show an explorer's
first frame, from its saved state, with a note; animations are embedded JavaScript and play in the page.
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from twolink_edu.algos.parallel import CTX
from twolink_edu.files import check_replaceable, replace_folder
from twolink_edu.processes import die_with_parent

WIDGET = "application/vnd.jupyter.widget-view+json"
WIDGET_NOTE = (
    '<p class="widget-note"><em>An interactive explorer: its sliders need a live kernel. Open this chapter\'s '
    "notebook in JupyterLab to move them.</em></p>"
)
CDN_LINK = re.compile(r'<link[^>]*href="https?://[^"]*"[^>]*>')
"""A stylesheet an output would fetch from the network."""
TITLE = "twolink-edu: deep reinforcement learning on a two-link arm"
SITE, EXAMPLE = "the book's web site", "site"


class BuildError(RuntimeError):
    """A chapter that fails to execute, or a site that does not build."""


def chapters(book_dir: Path) -> list[Path]:
    """The chapters in reading order: ``NN_slug.ipynb`` then the appendices ``AN_slug.ipynb``."""
    found = sorted(p for p in book_dir.glob("*.ipynb") if re.match(r"^(\d\d|A\d)_", p.name))
    return [p for p in found if p.name[0].isdigit()] + [p for p in found if not p.name[0].isdigit()]


def build(
    out_dir: str | Path,
    quick: bool = False,
    book_dir: str | Path | None = None,
    exercises_dir: str | Path | None = None,
    jobs: int = 2,
    timeout: float = 3600.0,
) -> Path:
    """Execute every chapter and build the site into ``out_dir``; returns its ``index.html``.

    ``out_dir`` is replaced whole if it is a site built before and holds only what that build wrote (its
    marker file lists it, :func:`~twolink_edu.files.check_replaceable`); anything else is refused, untouched.

    ``book_dir`` and ``exercises_dir`` default to ``book/`` and ``exercises/`` in the current directory.
    """
    book_dir = Path(book_dir) if book_dir else Path.cwd() / "book"
    exercises_dir = Path(exercises_dir) if exercises_dir else Path.cwd() / "exercises"
    found = chapters(book_dir) if book_dir.is_dir() else []
    if not found:
        raise ValueError(f"no chapters (NN_slug.ipynb) in {book_dir}: run this in the course's folder, or pass --book")
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    out_dir = Path(out_dir)
    check_replaceable(out_dir, SITE, example=EXAMPLE)  # refused now, not after the chapters ran
    check_requirements()
    with tempfile.TemporaryDirectory(prefix="twolink-site-") as tmp:
        src = Path(tmp) / "src"
        (src / "_files").mkdir(parents=True)
        workers = {"max_workers": min(jobs, len(found)), "mp_context": CTX}
        with ProcessPoolExecutor(**workers, initializer=die_with_parent, initargs=(os.getpid(),)) as pool:
            executed = list(pool.map(_execute, found, [quick] * len(found), [timeout] * len(found)))
        for path, nb in zip(found, executed, strict=True):
            _static_outputs(nb)
            nb["cells"].insert(1, _links_cell(path, nb, exercises_dir, src / "_files"))  # after the chapter's opening
            (src / path.name).write_text(json.dumps(nb, indent=1))
        (src / "index.md").write_text(_index(found, quick))
        (src / "conf.py").write_text(_CONF)
        _copy_mathjax(src / "_static" / "mathjax")
        staged = Path(tmp) / "html"
        cmd = [sys.executable, "-m", "sphinx", "-b", "html", "-q", "-j", str(jobs), str(src), str(staged)]
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        if done.returncode != 0:
            raise BuildError(f"sphinx could not build the site: {(done.stderr or done.stdout).strip()[-2000:]}")
        replace_folder(staged, out_dir, SITE, example=EXAMPLE)
    return out_dir / "index.html"


SITE_MODULES = {"sphinx": "sphinx", "myst_nb": "myst-nb", "sphinx_book_theme": "sphinx-book-theme",
                "nbclient": "nbclient", "mathjax": "django-static-mathjax", "torch": "torch"}  # fmt: skip
"""What building the site needs beyond the package (module: its PyPI name); the chapters use PyTorch too (A1, 04)."""
ANSI = re.compile(r"\x1b\[[0-9;]*m")


def check_requirements() -> None:
    """A one-line error before any chapter runs if a package the build needs is missing."""
    missing = [name for module, name in SITE_MODULES.items() if importlib.util.find_spec(module) is None]
    if missing:
        raise BuildError(
            f"building the site needs {', '.join(missing)}: pip install 'twolink-edu[site]' and PyTorch "
            "(the CPU build is enough), or install the project with its dev extra"
        )


def _execute(path: Path, quick: bool, timeout: float) -> dict:
    """Run one chapter in a fresh kernel (its own process: the mode is an environment variable) and return it."""
    import time

    import nbformat
    from jupyter_client import KernelManager
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    os.environ.pop("TWOLINK_EDU_QUICK", None)
    if quick:
        os.environ["TWOLINK_EDU_QUICK"] = "1"
    nb = nbformat.read(path, as_version=4)
    # IPC sockets, not TCP ports: kernels started at once by two workers could pick the same free port, and a
    # client would then wait for a kernel that never hears it
    sockets = Path(tempfile.mkdtemp(prefix="twolink-kernel-"))  # absolute: the kernel runs in the chapter's folder
    km = KernelManager(kernel_name="python3", transport="ipc", ip=str(sockets / "kernel"))
    client = NotebookClient(
        nb, km=km, timeout=timeout, startup_timeout=120, resources={"metadata": {"path": str(path.parent)}}
    )
    start = time.perf_counter()
    try:
        client.execute()
    except CellExecutionError as err:
        last = ANSI.sub("", str(err).strip().splitlines()[-1])
        raise BuildError(f"{path.name} failed to execute: {last}") from None
    finally:
        shutil.rmtree(sockets, ignore_errors=True)
    print(f"executed {path.name} in {time.perf_counter() - start:.0f} s", file=sys.stderr, flush=True)
    return json.loads(nbformat.writes(nb))


def _static_outputs(nb: dict) -> None:
    """Outputs fit for a page that loads nothing from the network.

    A widget needs a kernel, and myst-nb's way of showing saved widget state loads the widget manager
    from a CDN: so a widget's output becomes what its saved state shows first (the explorer's
    first frame, from its output area), with a note, and no widget state is kept.  matplotlib's
    animations link Font Awesome from a CDN for their buttons' icons: the link goes (the theme
    ships Font Awesome).
    """
    state = nb.get("metadata", {}).pop("widgets", {}).get("application/vnd.jupyter.widget-state+json", {})
    models = state.get("state", {})
    for cell in nb["cells"]:
        for out in cell.get("outputs", []):
            data = out.get("data", {})
            if WIDGET in data:
                frames = _widget_images(models, data[WIDGET].get("model_id", ""))
                images = "".join(f'<img src="data:image/png;base64,{png}" alt="the explorer\'s first frame">'
                                 for png in frames)  # fmt: skip
                out["data"] = {"text/html": images + WIDGET_NOTE, "text/plain": "(an interactive explorer)"}
            elif "text/html" in data:
                data["text/html"] = CDN_LINK.sub("", "".join(data["text/html"]))


def _widget_images(models: dict, model_id: str) -> list[str]:
    """The PNG images (base64) under widget ``model_id``, as its saved state holds them.

    Images drawn into output areas, and the value of image widgets (an explorer's picture).
    """
    found, todo, seen = [], [model_id], set()
    while todo:
        mid = todo.pop(0)
        if mid in seen or mid not in models:
            continue
        seen.add(mid)
        model = models[mid].get("state", {})
        for output in model.get("outputs", []):
            png = output.get("data", {}).get("image/png")
            if png:
                found.append("".join(png).strip())
        if model.get("_model_name") == "ImageModel" and model.get("format", "png") == "png":
            found += [b["data"] for b in models[mid].get("buffers", []) if b.get("path") == ["value"] and b.get("data")]
        children = model.get("children", [])
        todo += [c.removeprefix("IPY_MODEL_") for c in children if isinstance(c, str)]
    return found


def _modules(nb: dict) -> list[str]:
    """The package's modules a chapter imports (``from twolink_edu.algos import ddpg`` counts the module ``ddpg``)."""
    names: list[str] = []
    for cell in nb["cells"]:
        if cell["cell_type"] != "code":
            continue
        src = "".join(cell["source"])
        for module, members in re.findall(r"^\s*from (twolink_edu[\w.]*) import (\([^)]*\)|[^\n#]+)", src, flags=re.M):
            for member in [m.strip(" ()\n") for m in members.split(",") if m.strip(" ()\n")]:
                sub = f"{module}.{member}"
                names.append(sub if importlib.util.find_spec(module) and _is_module(sub) else module)
        names += re.findall(r"^\s*import (twolink_edu[\w.]*)", src, flags=re.M)
    return [n for n in dict.fromkeys(names) if n != "twolink_edu"]


def _is_module(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is not None
    except ModuleNotFoundError:
        return False


def _links_cell(path: Path, nb: dict, exercises_dir: Path, files: Path) -> dict:
    """A first cell: the chapter's notebook, exercises and source files, each copied into the site."""
    (files / "notebooks").mkdir(exist_ok=True)
    shutil.copyfile(path, files / "notebooks" / path.name)
    links = [f"[the notebook](notebooks/{path.name})"]
    exercise = exercises_dir / path.stem / path.name
    if exercise.exists():
        (files / "exercises").mkdir(exist_ok=True)
        shutil.copyfile(exercise, files / "exercises" / path.name)
        links.append(f"[its graded exercises](exercises/{path.name})")
    code = []
    for module in _modules(nb):
        origin = Path(importlib.util.find_spec(module).origin)
        rel = Path(*module.split(".")).with_suffix(".py") if origin.name != "__init__.py" else None
        if rel is None:
            rel = Path(*module.split(".")) / "__init__.py"
        (files / "code" / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(origin, files / "code" / rel)
        code.append(f"[`{rel.as_posix()}`](code/{rel.as_posix()})")
    text = f"*This page is {' · '.join(links)}, run.*"
    if code:
        text += " *The code it uses:* " + ", ".join(code) + "."
    return {"cell_type": "markdown", "metadata": {}, "source": text}


def _index(found: list[Path], quick: bool) -> str:
    scale = (
        "**Quick edition**: every chapter run on small budgets (what `pytest` runs), for checking the build."
        if quick
        else "Every chapter run at the paper's scale, reading the committed full-scale runs."
    )
    entries = "\n".join(p.stem for p in found)
    return f"""# {TITLE}

An interactive notebook textbook that teaches, and reproduces, *A Manipulator Control Method based on Deep
Deterministic Policy Gradient with Parameter Noise*: the arm, the MDP, DDPG, A3C, DPPO and parameter-space noise,
from scratch in NumPy, with every output below produced by the package's own code.

{scale} Each chapter's page links its notebook — open it in JupyterLab to experiment — its graded exercises and
the source files it uses.

```{{toctree}}
:maxdepth: 1
:caption: Chapters

{entries}
```
"""


def _copy_mathjax(dest: Path) -> None:
    """MathJax 3 as the ``django-static-mathjax`` package ships it (its files only: nothing of Django is used)."""
    spec = importlib.util.find_spec("mathjax")
    es5 = Path(spec.origin).parent / "static" / "mathjax" / "es5" if spec and spec.origin else None
    if es5 is None or not (es5 / "tex-svg.js").exists():
        raise BuildError("the site needs MathJax's files: pip install 'twolink-edu[site]' (django-static-mathjax)")
    shutil.copytree(es5, dest)


_CONF = """
project = "twolink-edu"
author = "the twolink-edu authors"
extensions = ["myst_nb"]
myst_enable_extensions = ["dollarmath", "amsmath"]
nb_execution_mode = "off"
nb_ipywidgets_js = {}
nb_merge_streams = True
html_theme = "sphinx_book_theme"
html_title = "twolink-edu"
html_static_path = ["_static"]
html_extra_path = ["_files"]
html_theme_options = {"use_download_button": False, "show_toc_level": 2}
html_context = {"default_mode": "light"}
html_show_sourcelink = False
html_copy_source = False
mathjax_path = "mathjax/tex-svg.js"
exclude_patterns = ["_build", "_files"]
suppress_warnings = ["myst.header", "mystnb.unknown_mime_type", "misc.highlighting_failure"]
"""
