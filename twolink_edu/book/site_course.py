"""The web edition's "Take the course" page: from the site into the course, step by step, for a student.

The steps are the README's section of the same name (a test keeps their commands equal). The course's repository
is a setting of the build (``book build --repository URL``, by default the repository the project's
``pyproject.toml`` names among its URLs); without one, the page says to get the course from the instructor
rather than link nowhere.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from twolink_edu import __version__

PAGE = "course"
"""The page's name in the site (``course.html``)."""
TITLE = "Take the course"
REPOSITORY_KEYS = ("repository", "source", "source code", "code")
"""The names of ``[project.urls]`` entries that give the course's repository, in order of preference."""

STEPS = [
    ('pip install -e ".[grading]"', "install, in the course's folder: the package, Jupyter and the grader"),
    ("twolink-edu exercises --into ../my-course", "the exercises into a course folder of your own"),
    ("jupyter lab ../my-course/", 'work: write each answer, run grader.check("q1") under it'),
    ("twolink-edu grade ../my-course/05_ddpg/05_ddpg.ipynb", "grade a saved notebook, question by question"),
]
"""``(command, what it does)`` of each step, as the README's "Take the course" shows them."""


def project_repository(pyproject: Path) -> str | None:
    """The course's repository as ``pyproject`` names it (``[project.urls]``: Repository, Source, ...), or None."""
    try:
        urls = tomllib.loads(pyproject.read_text()).get("project", {}).get("urls", {})
    except (OSError, tomllib.TOMLDecodeError):
        return None
    by_key = {str(k).strip().lower(): v for k, v in urls.items() if isinstance(v, str)}
    return next((by_key[k] for k in REPOSITORY_KEYS if k in by_key), None)


def check_repository(url: str) -> str:
    """``url`` if it can be a link to the course's repository (http or https), else a one-line error."""
    url = url.strip()
    if not url.startswith(("https://", "http://")) or any(c in url for c in " <>\"'`"):
        raise ValueError(
            f"--repository {url!r} is not a web address: give the course's git repository, e.g. --repository "
            "https://github.com/OWNER/twolink-edu"
        )
    return url


def _block(lines: list[tuple[str, str]]) -> str:
    width = max(len(c) for c, _ in lines) + 3
    return "```bash\n" + "\n".join(f"{c:{width}}# {what}" for c, what in lines) + "\n```"


def course_page(repository: str | None) -> str:
    """The page's Markdown (MyST): the steps, with the repository's link if there is one."""
    wheel = f"twolink_edu-{__version__}-py3-none-any.whl"
    if repository:
        get = (
            f"The course lives in its repository, [{repository}]({repository}). Install the package straight from it, "
            f'in a virtual environment of its own: `pip install "twolink-edu[grading] @ git+{repository}"`. Or clone '
            f"it (`git clone {repository}`) and install from the clone's folder:"
        )
    else:
        get = (
            "This edition was built without a link to the course's repository: ask your instructor for the course, "
            f'either the package as a wheel, which you install with `pip install "{wheel}[grading]"` (the name of '
            "the file you were given), or the course's folder, in which you install with:"
        )
    return f"""# {TITLE}

What you get: the package `twolink_edu` (the library the chapters build, Jupyter, and the grader's command
`twolink-edu`), and with it the graded exercises of chapters 01–09 and 11, one notebook each with its *public tests*.
What you do not get: the worked solutions (see the end of this page).

## 1. Install

{get}

```bash
{STEPS[0][0]}
```

Python 3.11 or newer, in a virtual environment of its own (`python3 -m venv .venv && . .venv/bin/activate`);
PyTorch is not needed for the exercises.

## 2. The exercises into a course folder

```bash
{STEPS[1][0]}
```

puts every exercise into a folder of your own (here `my-course/`, beside the course's folder; any folder will do):
one folder per chapter, e.g. `my-course/05_ddpg/` with the notebook `05_ddpg.ipynb` and its `tests/`. Run it again
whenever you like: a file is replaced only if `twolink-edu` put it there and nobody changed it since (each folder's
`.twolink-edu` file records what it wrote). A notebook you have started is never overwritten: the command then says
which file has changed and writes nothing, and `--force` keeps your file beside the fresh one, as
`05_ddpg.mine.ipynb`. A chapter's page also offers its exercise alone, as a zip of the same folder: unzip it into
your course folder before you start it (unzip would write over a started notebook; the command above never does).

## 3. Work

```bash
{STEPS[2][0]}
```

opens the course folder in JupyterLab. Run a notebook's first cell (it starts the checks), then, for each question,
replace the `...` in the function with your code and run the cell. Keep the function's name and arguments: the tests
call it by that name. An answer may use NumPy, not the `twolink_edu` package.

## 4. Check your answers

Under each answer, `grader.check("q1")` runs that question's public tests on your function and says which pass; a
failing one says what it called, what it expected and what it got. They are feedback, and you can read them in the
exercise's `tests/` folder.

## 5. Be graded

Save the notebook, then

```bash
{STEPS[3][0]}
```

runs a copy of it from the top in a fresh process and prints a score for each question and why each test passed or
failed. The points of a grade come from *hidden tests*, with inputs drawn anew at each grading: those live in the
instructor's masters. Where they are (in a clone of the repository, from its folder), `twolink-edu grade` uses them
and grades as your instructor will; elsewhere it uses the public tests beside your notebook, and its report says
that this is a practice grade. Your grade is the one your instructor's run gives the notebook you hand in.

## Where the worked solutions are, and are not

Not in what a student gets: the package (and a wheel of it) carries the exercises and their public tests, never the
solutions; your course folder holds only what you write; and this site shows the functions the exercises ask for by
their signature and docstring only. The worked solutions are the instructor's masters, `solutions/` of the course's
repository, which also hold the hidden tests the grade comes from: an instructor hands students the package (`pip
wheel --no-deps -w dist .` in the course's folder makes the wheel), not that folder. Whether and when you see the
solutions is your instructor's decision.

## All the steps

{_block(STEPS)}
"""
