"""The static HTML edition of the book: every chapter executed, then built into a web site (Sphinx and myst-nb).

``twolink-edu book build [--quick] [--pdf] [--out DIR]`` calls :func:`build`, from a course checkout (the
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
``--pdf`` prints the built site into one PDF in its folder too (:mod:`twolink_edu.book.site_pdf`).
"""

from __future__ import annotations

import html
import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from twolink_edu.book import site_course, site_pdf
from twolink_edu.book.site_files import links_cell
from twolink_edu.files import check_replaceable, locked, replace_folder
from twolink_edu.processes import CTX, die_with_parent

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
    on_executed: Callable[[Path, dict], None] | None = None,
    repository: str | None = None,
    pdf: bool = False,
) -> Path:
    """Execute every chapter and build the site into ``out_dir``; returns its ``index.html``.

    ``out_dir`` is replaced whole if it is a site built before and holds only what that build wrote (its
    marker file lists it, :func:`~twolink_edu.files.check_replaceable`); anything else is refused, untouched.

    ``book_dir`` and ``exercises_dir`` default to ``book/`` and ``exercises/`` in the current directory.
    ``on_executed(path, nb)`` sees each chapter as it ran (the cells' timestamps in their metadata), before the
    site's changes to it: :mod:`twolink_edu.book.cell_times` reads the cells' times from it. ``repository``: the
    course's repository, which the "Take the course" page links (default: the one ``pyproject.toml`` beside
    ``book_dir`` names among its project URLs; none: the page says to get the course from the instructor).
    ``pdf``: the site printed into one PDF too, in the site's folder (:mod:`twolink_edu.book.site_pdf`).
    """
    book_dir = Path(book_dir) if book_dir else Path.cwd() / "book"
    exercises_dir = Path(exercises_dir) if exercises_dir else Path.cwd() / "exercises"
    found = chapters(book_dir) if book_dir.is_dir() else []
    if not found:
        raise ValueError(f"no chapters (NN_slug.ipynb) in {book_dir}: run this in the course's folder, or pass --book")
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    if repository is None:
        repository = site_course.project_repository(book_dir.parent / "pyproject.toml")
    repository = site_course.check_repository(repository) if repository else None
    out_dir = Path(out_dir)
    check_replaceable(out_dir, SITE, example=EXAMPLE)  # refused now, not after the chapters ran
    check_requirements()
    if pdf:
        site_pdf.chromium()  # Chromium and Playwright, before any chapter runs
    with locked(out_dir, "--out folder"), tempfile.TemporaryDirectory(prefix="twolink-site-") as tmp:
        src = Path(tmp) / "src"
        (src / "_files").mkdir(parents=True)
        workers = {"max_workers": min(jobs, len(found)), "mp_context": CTX}
        with ProcessPoolExecutor(**workers, initializer=die_with_parent, initargs=(os.getpid(),)) as pool:
            executed = list(pool.map(_execute, found, [quick] * len(found), [timeout] * len(found)))
        for path, nb in zip(found, executed, strict=True):
            if on_executed is not None:
                on_executed(path, nb)
            _static_outputs(nb)
            nb["cells"].insert(1, links_cell(path, nb, exercises_dir, src / "_files"))  # after the chapter's opening
            (src / path.name).write_text(json.dumps(nb, indent=1))
        readme = book_dir.parent / "README.md"  # the course's README: the chapters refer to it
        if readme.is_file():
            (src / "readme.md").write_text(readme.read_text())
        (src / "index.md").write_text(_index(found, quick, readme.is_file()))
        (src / f"{site_course.PAGE}.md").write_text(site_course.course_page(repository))
        (src / "conf.py").write_text(_CONF)
        _copy_mathjax(src / "_static" / "mathjax")
        (src / "_static" / "twolink.css").write_text(CSS)
        staged = Path(tmp) / "html"
        cmd = [sys.executable, "-m", "sphinx", "-b", "html", "-q", "-j", str(jobs), str(src), str(staged)]
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        if done.returncode != 0:
            raise BuildError(f"sphinx could not build the site: {(done.stderr or done.stdout).strip()[-2000:]}")
        if pdf:
            site_pdf.write_into(staged, quick, TITLE, owned=False)  # listed by the marker with the site's pages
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


WORDS_CELL = "from twolink_edu.figure import show_with_words\nshow_with_words(get_ipython())"
"""The cell run before a chapter's own: every figure it shows carries its words (:mod:`twolink_edu.figure`)."""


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
    nb.cells.insert(0, nbformat.v4.new_code_cell(WORDS_CELL))  # run first, and taken out again below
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
        if km.has_kernel:  # a kernel manager we made: nbclient leaves its kernel running, so stop it here
            km.shutdown_kernel(now=True)
        shutil.rmtree(sockets, ignore_errors=True)
    del nb.cells[0]
    print(f"executed {path.name} in {time.perf_counter() - start:.0f} s", file=sys.stderr, flush=True)
    return json.loads(nbformat.writes(nb))


def _static_outputs(nb: dict) -> None:
    """Outputs fit for a page that loads nothing from the network.

    A widget needs a kernel, and myst-nb's way of showing saved widget state loads the widget manager
    from a CDN: so a widget's output becomes what its saved state shows first (the explorer's
    first frame, from its output area), with a note, and no widget state is kept.  matplotlib's
    animations link Font Awesome from a CDN for their buttons' icons: the link goes (the theme
    ships Font Awesome).  A figure whose output carries its words (:mod:`twolink_edu.figure`) becomes an image
    with them as its ``alt``.
    """
    state = nb.get("metadata", {}).pop("widgets", {}).get("application/vnd.jupyter.widget-state+json", {})
    models = state.get("state", {})
    for cell in nb["cells"]:
        for out in cell.get("outputs", []):
            data = out.get("data", {})
            if WIDGET in data:
                model_id = data[WIDGET].get("model_id", "")
                frames = _widget_images(models, model_id)
                if not frames:  # a progress bar (tqdm's in a notebook): the text it shows
                    text = _widget_text(models, model_id) or "(a widget with nothing saved to show)"
                    out["data"] = {"text/html": f"<pre>{html.escape(text)}</pre>", "text/plain": text}
                    continue
                images = "".join(_image(png, alt or "the explorer's first frame") for png, alt in frames)
                settings = ", ".join(f"{name} = {value}" for name, value in _widget_controls(models, model_id))
                caption = f'<p class="widget-caption">The first frame{f", at {settings}" if settings else ""}.</p>'
                out["data"] = {"text/html": images + caption + WIDGET_NOTE, "text/plain": "(an interactive explorer)"}
            elif "text/html" in data:
                data["text/html"] = CDN_LINK.sub("", "".join(data["text/html"]))
            elif "image/png" in data and out.get("metadata", {}).get("image/png", {}).get("alt"):
                png, alt = "".join(data["image/png"]).strip(), out["metadata"]["image/png"]["alt"]
                out["data"] = {"text/html": _image(png, alt), "text/plain": "(a figure)"}


def _image(png: str, alt: str) -> str:
    """A PNG (base64) as an image with its words (:func:`twolink_edu.figure.alt_text`): what a screen reader says."""
    return f'<img class="figure-image" src="data:image/png;base64,{png}" alt="{html.escape(alt, quote=True)}">'


def _widget_models(models: dict, model_id: str):
    """The widget ``model_id`` and every widget inside it, as their saved states, breadth first."""
    todo, seen = [model_id], set()
    while todo:
        mid = todo.pop(0)
        if mid in seen or mid not in models:
            continue
        seen.add(mid)
        yield mid, models[mid]
        children = models[mid].get("state", {}).get("children", [])
        todo += [c.removeprefix("IPY_MODEL_") for c in children if isinstance(c, str)]


def _widget_controls(models: dict, model_id: str) -> list[tuple[str, str]]:
    """``(description, value)`` of each slider or drop-down inside the widget as saved: an explorer's first setting."""
    found = []
    for _, model in _widget_models(models, model_id):
        state = model.get("state", {})
        kind, name = state.get("_model_name", ""), str(state.get("description", "")).rstrip(": ")
        if kind.endswith("SliderModel") and name:
            value = state.get("value")
            found.append((name, f"{value:.3g}" if isinstance(value, float) else str(value)))
        elif kind == "DropdownModel" and name and state.get("index") is not None:
            labels = state.get("_options_labels", [])
            found.append((name, str(labels[state["index"]]) if state["index"] < len(labels) else "?"))
    return found


def _widget_text(models: dict, model_id: str) -> str:
    """What a widget without images shows as text: its labels and, for a progress bar, the bar (tqdm's layout)."""
    parts = []
    for _, model in _widget_models(models, model_id):
        state = model.get("state", {})
        kind = state.get("_model_name", "")
        if kind == "HTMLModel" and state.get("value"):
            parts.append(html.unescape(re.sub(r"<[^>]+>", "", state["value"])).strip())
        elif kind in ("FloatProgressModel", "IntProgressModel") and state.get("max"):
            filled = round(20 * float(state.get("value", 0)) / float(state["max"]))
            parts.append("|" + "#" * filled + " " * (20 - filled) + "|")
    return " ".join(p for p in parts if p)


def _widget_images(models: dict, model_id: str) -> list[tuple[str, str]]:
    """The PNG images (base64) under widget ``model_id``, as its saved state holds them, each with its alt text
    (empty where the state keeps none).

    Images drawn into output areas, and the value of image widgets (an explorer's picture).
    """
    found = []
    for _, entry in _widget_models(models, model_id):
        model = entry.get("state", {})
        for output in model.get("outputs", []):
            png = output.get("data", {}).get("image/png")
            if png:
                found.append(("".join(png).strip(), output.get("metadata", {}).get("image/png", {}).get("alt", "")))
        if model.get("_model_name") == "ImageModel" and model.get("format", "png") == "png":
            values = [b["data"] for b in entry.get("buffers", []) if b.get("path") == ["value"] and b.get("data")]
            found += [(value, model.get("tooltip") or "") for value in values]
    return found


def _chapter_table(found: list[Path]) -> str:
    """Chapter 00's table of the chapters, each name a link to its page (rows of chapters not found are left out)."""
    by_number = {p.name.split("_")[0]: p for p in found}
    first = json.loads(found[0].read_text())["cells"][0]["source"]
    rows = [line for line in "".join(first).splitlines() if line.startswith("|")]
    table = rows[:2]
    for row in rows[2:]:
        cells = [c.strip() for c in row.strip("|").split("|")]
        if cells[0] in by_number:
            cells[1] = f"[{cells[1]}]({by_number[cells[0]].name})"
            table.append("| " + " | ".join(cells) + " |")
    return "\n".join(table)


def _index(found: list[Path], quick: bool, readme: bool = False) -> str:
    scale = (
        "**Quick edition**: every chapter run on small budgets (what `pytest` runs), for checking the build."
        if quick
        else "Every chapter run at the paper's scale, reading the committed full-scale runs."
    )
    entries = "\n".join(p.stem for p in found)
    about = (
        "\n* **The README.** The project's own guide, which the chapters refer to (the errata, the results, the speed "
        "tables, the commands): [README](readme.md).\n"
        if readme
        else ""
    )
    pages = "\n".join([site_course.PAGE, *(["readme"] if readme else [])])
    project = f"\n```{{toctree}}\n:hidden:\n:caption: The project\n\n{pages}\n```\n"
    return f"""# {TITLE}

An interactive notebook textbook that teaches, and reproduces, *A Manipulator Control Method based on Deep
Deterministic Policy Gradient with Parameter Noise*: the arm, the MDP, DDPG, A3C, DPPO and parameter-space noise,
from scratch in NumPy, with every output below produced by the package's own code. {scale}

## The chapters

{_chapter_table(found)}

## How to start

* **Read it here.** Each page is a chapter as it ran. The line at its top leads to its notebook, its graded
  exercise and the source files it uses, each function it prints linked where it stands in its file.
* **Take the course.** [{site_course.TITLE}]({site_course.PAGE}.md): where the course is, how to install it, the
  exercises into a course folder of your own, checking your answers, being graded, and where the worked solutions
  are.
* **Run it yourself.** In the course's folder (the page above says how to get it), install as its README's Quick
  start says (`pip install torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu && pip install -e
  ".[dev]"`), then `jupyter lab book/` (add `TWOLINK_EDU_QUICK=1` in front for the small budgets): every cell can
  then be changed and run again, and every explorer's sliders move.
{about}
```{{toctree}}
:hidden:
:maxdepth: 1
:caption: Chapters

{entries}
```
{project}"""


CSS = (
    """
/* Output is printed in lines of up to 120 characters: a block never wraps them again; wider than the column, it
   scrolls sideways, and a shadow at its edge shows that more lies that way. */
div.cell_output pre, div.output pre {
  white-space: pre; overflow-x: auto; font-size: 0.78em;
  background:
    linear-gradient(to right, var(--pst-color-surface) 30%, transparent) left / 2em 100% no-repeat local,
    linear-gradient(to left, var(--pst-color-surface) 30%, transparent) right / 2em 100% no-repeat local,
    radial-gradient(farthest-side at 0 50%, rgba(0, 0, 0, .25), transparent) left / 0.8em 100% no-repeat scroll,
    radial-gradient(farthest-side at 100% 50%, rgba(0, 0, 0, .25), transparent) right / 0.8em 100% no-repeat scroll,
    var(--pst-color-surface);
}
/* A display equation wider than the column scrolls the same way, with the same cue. */
mjx-container[display="true"] {
  overflow-x: auto; overflow-y: hidden; max-width: 100%;
  background:
    linear-gradient(to right, var(--pst-color-background) 30%, transparent) left / 2em 100% no-repeat local,
    linear-gradient(to left, var(--pst-color-background) 30%, transparent) right / 2em 100% no-repeat local,
    radial-gradient(farthest-side at 0 50%, rgba(0, 0, 0, .25), transparent) left / 0.8em 100% no-repeat scroll,
    radial-gradient(farthest-side at 100% 50%, rgba(0, 0, 0, .25), transparent) right / 0.8em 100% no-repeat scroll;
}
/* At a laptop's width the page's contents fold into a menu in its header (open on hover or keyboard focus), so that
   the article takes the width and 120-character output fits; prose keeps a readable measure. */
@media (min-width: 1200px) and (max-width: 1599.98px) {
  .bd-main .bd-content .bd-article-container { max-width: 100%; }
  .bd-sidebar-secondary {
    position: fixed; top: 0.25rem; right: 8rem; width: 20rem; max-height: 2.5rem; overflow: hidden; z-index: 1030;
    padding: 0 1rem; border: 1px solid var(--pst-color-border); border-radius: 0.4rem;
    background: var(--pst-color-background);
  }
  .bd-sidebar-secondary .onthispage { height: 2.5rem; min-height: 2.5rem; }
  .bd-sidebar-secondary .onthispage::after { content: " \\25BE"; }
  .bd-sidebar-secondary:hover, .bd-sidebar-secondary:focus-within {
    max-height: 80vh; overflow-y: auto; box-shadow: 0 0.2rem 0.5rem var(--pst-color-shadow);
  }
}
.bd-article p, .bd-article li, .bd-article h1, .bd-article h2, .bd-article h3 { max-width: 52rem; }
.bd-page-width { max-width: 100rem; }
/* one search box, the sidebar's: the theme's empty top bar holds only a second one */
header.bd-header { display: none; }
div.cell_output img { max-width: 100%; height: auto; }
/* a table's long names (a module's path, say) break inside their cell: every column stays in sight */
article td code, article td code span.pre, article th code, article td a {
  white-space: normal; overflow-wrap: anywhere;
}
/* where the keyboard is, always seen: the theme turns some buttons' focus ring off */
a:focus-visible, button:focus-visible, input:focus-visible, summary:focus-visible, [tabindex]:focus-visible {
  outline: 3px solid #1a5fb4 !important; outline-offset: 2px;
}
.widget-caption { font-size: 0.9em; color: #555; }
"""
    + site_pdf.PRINT_CSS
)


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
nb_render_markdown_format = "gfm"
html_theme = "sphinx_book_theme"
html_title = "twolink-edu"
html_static_path = ["_static"]
html_css_files = ["twolink.css"]
html_extra_path = ["_files"]
html_theme_options = {"use_download_button": False, "show_toc_level": 2}
html_context = {"default_mode": "light"}
html_show_sourcelink = False
html_copy_source = False
mathjax_path = "mathjax/tex-svg.js"
exclude_patterns = ["_build", "_files"]
suppress_warnings = ["myst.header", "mystnb.unknown_mime_type", "misc.highlighting_failure"]
"""
