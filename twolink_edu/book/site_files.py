"""What a chapter's page in the HTML edition leads to: its notebook, its graded exercise and the code it uses.

Each is a file inside the site (so the folder can be published as it is): the notebook itself (a
download), the exercise as a zip of its folder -- the notebook and the ``tests/`` that
``grader.check`` reads -- and every source file the chapter imports, as a page of its own with an
anchor on each line (``#L12``) and on each function and class (``#DDPG.learn``), the functions the
chapter prints linked by those anchors.
"""

from __future__ import annotations

import ast
import html
import importlib.util
import re
import shutil
import zipfile
from pathlib import Path

from twolink_edu.files import files_we_made

FROM_IMPORT = re.compile(r"^\s*from (twolink_edu[\w.]*) import (\([^)]*\)|[^\n#]+)", flags=re.M)
SHOW = re.compile(r"\bshow\(([\w.]+)\)")


def _is_module(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is not None
    except ModuleNotFoundError:
        return False


def imported_names(nb: dict) -> dict[str, str]:
    """Each name a chapter's cells import from the package -> what it is (``ddpg`` -> ``twolink_edu.algos.ddpg``,
    ``EpisodesNear`` -> ``twolink_edu.book.verdicts.EpisodesNear``)."""
    names: dict[str, str] = {}
    for cell in nb["cells"]:
        if cell["cell_type"] != "code":
            continue
        src = "".join(cell["source"])
        for module, members in FROM_IMPORT.findall(src):
            for member in (m.strip(" ()\n") for m in members.split(",")):
                name, _, alias = member.partition(" as ")
                if name:
                    names[(alias or name).strip()] = f"{module}.{name.strip()}"
        for module in re.findall(r"^\s*import (twolink_edu[\w.]*)", src, flags=re.M):
            names[module] = module
    return names


def modules(nb: dict) -> list[str]:
    """The package's modules a chapter imports (``from twolink_edu.algos import ddpg`` counts the module ``ddpg``)."""
    found = []
    for target in imported_names(nb).values():
        found.append(target if _is_module(target) else target.rpartition(".")[0])
    return [m for m in dict.fromkeys(found) if m != "twolink_edu"]


def shown(nb: dict) -> list[tuple[str, str]]:
    """``(module, qualname)`` of each object the chapter's ``show(...)`` calls print, in order."""
    names, found = imported_names(nb), []
    for cell in nb["cells"]:
        if cell["cell_type"] != "code":
            continue
        for expr in SHOW.findall("".join(cell["source"])):
            head, _, rest = expr.partition(".")
            if head not in names:
                continue
            target = f"{names[head]}.{rest}" if rest else names[head]
            parts = target.split(".")
            for i in range(len(parts) - 1, 0, -1):  # the longest prefix that is a module
                if _is_module(".".join(parts[:i])):
                    found.append((".".join(parts[:i]), ".".join(parts[i:])))
                    break
    return list(dict.fromkeys(found))


def source_path(module: str) -> tuple[Path, Path]:
    """A module's file and its path in the site (``twolink_edu/algos/ddpg.py``)."""
    origin = Path(importlib.util.find_spec(module).origin)
    rel = Path(*module.split(".")) / "__init__.py" if origin.name == "__init__.py" else Path(*module.split("."))
    return origin, rel if rel.suffix == ".py" else rel.with_suffix(".py")


def anchors(source: str) -> dict[int, str]:
    """The line of each function and class (methods as ``Class.method``) -> its qualified name."""
    found: dict[int, str] = {}

    def walk(body, prefix: str) -> None:
        for node in body:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                line = min([node.lineno, *(d.lineno for d in node.decorator_list)])
                found[line] = prefix + node.name
                if isinstance(node, ast.ClassDef):
                    walk(node.body, f"{prefix}{node.name}.")

    walk(ast.parse(source).body, "")
    return found


def graded_bodies(module: str) -> dict[str, str]:
    """The functions of ``module`` whose bodies are graded answers -> the line the site shows in place of each body."""
    from twolink_edu.book.show import stand_in
    from twolink_edu.grading.references import REFERENCES

    found = {}
    for exercise, questions in REFERENCES.items():
        for question, refs in questions.items():
            for ref in refs:
                name, _, qualname = ref.partition(":")
                if name == module:
                    found[qualname] = stand_in(exercise, question)
    return found


def _hidden_lines(source: str, hidden: dict[str, str]) -> dict[int, tuple[int, str]]:
    """For each hidden function: the first line of its body after the docstring -> (its last line, the stand-in)."""
    spans = {}

    def walk(body, prefix: str) -> None:
        for node in body:
            if isinstance(node, ast.ClassDef):
                walk(node.body, f"{prefix}{node.name}.")
            elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and prefix + node.name in hidden:
                statements = node.body[1:] if ast.get_docstring(node) else node.body
                if statements:
                    indent = " " * statements[0].col_offset
                    spans[statements[0].lineno] = (node.end_lineno, indent + hidden[prefix + node.name])

    walk(ast.parse(source).body, "")
    return spans


def source_page(source: str, title: str, hidden: dict[str, str] | None = None) -> str:
    """A source file as an HTML page: one anchored line each (``#L12``), and an anchor on each definition.

    The bodies of the functions in ``hidden`` (graded answers, :func:`graded_bodies`) are replaced by their stand-in
    line, as the book's ``show`` prints them: the site never shows an exercise's answer.
    """
    names, spans = anchors(source), _hidden_lines(source, hidden or {})
    rows, skip_to = [], 0
    for n, line in enumerate(source.splitlines(), start=1):
        if n <= skip_to:
            continue
        if n in spans:
            skip_to, line = spans[n]
        name = f'<a id="{html.escape(names[n])}"></a>' if n in names else ""
        number = f'<a class="n" href="#L{n}">{n:4d}</a>'
        rows.append(f'<span class="line" id="L{n}">{name}{number}  {html.escape(line)}</span>')
    # line numbers in #767676: a contrast of 4.5 to the white page (WCAG AA's for text) and of 4.6 to the black code
    # beside them (a link told apart from its text by colour alone needs 3)
    style = "body{font-family:monospace;margin:1em}pre{line-height:1.35}.n{color:#767676;text-decoration:none}"
    style += ".line:target{background:#fff3b0}"
    head = f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
    body = f"<style>{style}</style></head><body><main><h1>{html.escape(title)}</h1><pre>" + "\n".join(rows)
    return head + body + "</pre></main></body></html>"


def _zip_exercise(folder: Path, archive: Path) -> None:
    """The exercise's folder as a zip: the files ``twolink-edu exercises`` made there (its marker lists them), not
    what a run of the grader or a student left beside them (a log, notes)."""
    made = files_we_made(folder) or [p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()]
    with zipfile.ZipFile(archive, "w", zipfile.ZIP_DEFLATED) as z:
        for name in sorted(made):
            if (folder / name).is_file():
                z.write(folder / name, f"{folder.name}/{name}")


def links_cell(path: Path, nb: dict, exercises_dir: Path, files: Path) -> dict:
    """The cell at the top of a chapter's page: links to its notebook, exercise and code, each copied into the site."""
    (files / "notebooks").mkdir(parents=True, exist_ok=True)
    shutil.copyfile(path, files / "notebooks" / path.name)
    links = [f'<a class="chapter-notebook" href="notebooks/{path.name}" download>the notebook</a>']
    exercise = exercises_dir / path.stem
    if (exercise / path.name).exists():
        (files / "exercises").mkdir(exist_ok=True)
        _zip_exercise(exercise, files / "exercises" / f"{path.stem}.zip")
        links.append(
            f'<a class="chapter-exercise" href="exercises/{path.stem}.zip" download>its graded exercises</a> (a zip of '
            "the notebook and the tests its checks read, to unzip into your course folder: "
            '<a class="chapter-course" href="course.html">Take the course</a>)'
        )
    code = []
    for module in modules(nb):
        origin, rel = source_path(module)
        page = files / "code" / f"{rel.as_posix()}.html"
        page.parent.mkdir(parents=True, exist_ok=True)
        page.write_text(source_page(origin.read_text(), rel.as_posix(), graded_bodies(module)))
        code.append(f'<a class="chapter-code" href="code/{rel.as_posix()}.html"><code>{rel.as_posix()}</code></a>')
    prints = []
    for module, qualname in shown(nb):
        rel = source_path(module)[1].as_posix()
        prints.append(f'<a class="chapter-shown" href="code/{rel}.html#{qualname}"><code>{qualname}</code></a>')
    text = f"<p><em>This page is {' · '.join(links)}, as it ran.</em>"
    if code:
        text += " <em>The code it uses:</em> " + ", ".join(code) + "."
    if prints:
        text += " <em>The functions it prints, in their files:</em> " + ", ".join(prints) + "."
    return {"cell_type": "markdown", "metadata": {}, "source": f'<div class="chapter-links">{text}</p></div>'}
