"""What the HTML edition makes of a chapter without building it: saved widgets, the links cell, source pages."""

import json
from pathlib import Path

import pytest

from twolink_edu.book import site, site_files

ROOT = Path(__file__).resolve().parents[1]


def _widget_output(model_id: str) -> dict:
    data = {site.WIDGET: {"model_id": model_id, "version_major": 2}, "text/plain": "HBox(children=(...))"}
    return {"output_type": "display_data", "data": data, "metadata": {}}


def test_a_saved_progress_bar_shows_its_text_and_an_explorer_its_frame_and_setting():
    models = {
        "bar": {"state": {"_model_name": "HBoxModel", "children": ["IPY_MODEL_a", "IPY_MODEL_p", "IPY_MODEL_b"]}},
        "a": {"state": {"_model_name": "HTMLModel", "value": "DDPG (gaussian noise): 100%"}},
        "p": {"state": {"_model_name": "FloatProgressModel", "value": 100.0, "max": 100.0}},
        "b": {"state": {"_model_name": "HTMLModel", "value": " 100/100 [00:20&lt;00:00]"}},
        "ex": {"state": {"_model_name": "VBoxModel", "children": ["IPY_MODEL_s", "IPY_MODEL_o"]}},
        "s": {"state": {"_model_name": "FloatSliderModel", "description": "σ", "value": 0.1}},
        "o": {"state": {"_model_name": "OutputModel", "outputs": [{"data": {"image/png": "iVBORw0KGgo="}}]}},
    }
    nb = {
        "metadata": {"widgets": {"application/vnd.jupyter.widget-state+json": {"state": models}}},
        "cells": [{"cell_type": "code", "outputs": [_widget_output("bar"), _widget_output("ex")]}],
    }
    site._static_outputs(nb)
    bar, explorer = (out["data"]["text/html"] for out in nb["cells"][0]["outputs"])
    assert (
        "DDPG (gaussian noise): 100%" in bar and "|####################|" in bar and "100/100 [00:20&lt;00:00]" in bar
    )
    assert "live kernel" not in bar  # a progress bar is not an explorer
    assert (
        'src="data:image/png;base64,iVBORw0KGgo="' in explorer
        and "at σ = 0.1" in explorer
        and "live kernel" in explorer
    )


def test_a_chapters_links_cell_copies_what_it_links(tmp_path):
    chapter = ROOT / "book" / "09_parameter_noise.ipynb"
    nb = json.loads(chapter.read_text())
    cell = site_files.links_cell(chapter, nb, ROOT / "exercises", tmp_path)
    html = cell["source"]
    assert 'href="notebooks/09_parameter_noise.ipynb"' in html and (tmp_path / "notebooks" / chapter.name).is_file()
    assert (
        'href="exercises/09_parameter_noise.zip"' in html
        and (tmp_path / "exercises" / "09_parameter_noise.zip").is_file()
    )
    shown = 'href="code/twolink_edu/noise.py.html#ParamExploration.begin_episode"'
    assert shown in html  # the chapter prints it with show(...)
    page = (tmp_path / "code" / "twolink_edu" / "noise.py.html").read_text()
    assert 'id="ParamExploration.begin_episode"' in page and 'id="L1"' in page and "&lt;" not in page.split("<pre>")[0]


def test_a_source_page_anchors_every_line_and_definition():
    source = "import x\n\n\nclass A:\n    @property\n    def b(self):\n        return '<b>'\n"
    page = site_files.source_page(source, "t.py")
    assert all(f'id="L{n}"' in page for n in range(1, 8))
    assert 'id="A"' in page and 'id="A.b"' in page and "&#x27;&lt;b&gt;&#x27;" in page
    assert site_files.anchors(source) == {4: "A", 5: "A.b"}  # a decorated method: from its decorator's line


def test_a_source_page_never_shows_a_graded_answer():
    """The site's page of kinematics.py shows dh_transform's head and docstring, then the book's stand-in line."""
    import inspect
    import textwrap

    from twolink_edu import kinematics

    hidden = site_files.graded_bodies("twolink_edu.kinematics")
    assert "dh_transform" in hidden
    page = site_files.source_page(inspect.getsource(kinematics), "kinematics.py", hidden)
    code = textwrap.dedent(inspect.getsource(kinematics.dh_transform))
    body = [line.strip() for line in code.split('"""')[-1].splitlines() if len(line.strip()) > 8]
    assert body and not [line for line in body if html_escape(line) in page], "the answer's lines are on the page"
    assert "hidden: exercises/01_two_link_arm/, question 1" in page and 'id="dh_transform"' in page


def html_escape(text: str) -> str:
    import html

    return html.escape(text)


def test_an_exercise_zip_holds_only_the_files_the_exercises_command_made(tmp_path):
    import json
    import zipfile

    from twolink_edu.book.site_files import _zip_exercise
    from twolink_edu.files import MARKER

    folder = tmp_path / "05_ddpg"
    (folder / "tests").mkdir(parents=True)
    for name in ("05_ddpg.ipynb", "tests/q1.py", ".OTTER_LOG", "my_notes.txt"):
        (folder / name).write_text(name)
    record = {"made_by": "twolink-edu", "files": ["05_ddpg.ipynb", "tests/q1.py"]}
    (folder / MARKER).write_text(json.dumps(record))
    _zip_exercise(folder, tmp_path / "05_ddpg.zip")
    with zipfile.ZipFile(tmp_path / "05_ddpg.zip") as z:
        assert sorted(z.namelist()) == ["05_ddpg/05_ddpg.ipynb", "05_ddpg/tests/q1.py"]  # no grader log, no notes


# --- the Take the course page -----------------------------------------------------------------------------------
def test_the_course_page_links_the_repository_given_and_otherwise_sends_a_student_to_the_instructor(tmp_path):
    from twolink_edu.book import site_course

    url = "https://example.org/course/twolink-edu"
    page = site_course.course_page(url)
    assert f"[{url}]({url})" in page and f'git+{url}"' in page and "ask your instructor" not in page
    page = site_course.course_page(None)
    assert "http" not in page and "ask your instructor for the course" in page  # no dead link: where to get it
    for command, _ in site_course.STEPS:
        assert command in page
    pyproject = tmp_path / "pyproject.toml"
    pyproject.write_text(
        '[project]\nname = "x"\n[project.urls]\nHomepage = "https://a.org"\nSource = "https://b.org"\n'
    )
    assert site_course.project_repository(pyproject) == "https://b.org"  # the repository, not the home page
    pyproject.write_text('[project]\nname = "x"\n')
    assert site_course.project_repository(pyproject) is None
    assert site_course.project_repository(tmp_path / "none.toml") is None
    with pytest.raises(ValueError, match="is not a web address"):
        site_course.check_repository("github.com/x/y")


def test_book_build_refuses_a_repository_that_is_no_web_address_in_one_line_before_running_a_chapter(tmp_path, capsys):
    from twolink_edu.cli import main

    out = tmp_path / "site"
    argv = ["book", "build", "--book", str(ROOT / "book"), "--out", str(out), "--repository", "not a url"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("twolink-edu: error: --repository") and "\n" not in err and not out.exists()


def test_the_landing_page_and_chapter_00_lead_to_the_course_page_and_agree_with_it():
    from twolink_edu.book import site_course

    index = site._index(site.chapters(ROOT / "book"), quick=True, readme=True)
    assert f"]({site_course.PAGE}.md)" in index and f"\n{site_course.PAGE}\nreadme\n" in index  # linked, in the nav
    assert "In a clone of the course" not in index
    intro = "".join("".join(c["source"]) for c in json.loads((ROOT / "book" / "00_how_to_read.ipynb").read_text())
                    ["cells"] if c["cell_type"] == "markdown")  # fmt: skip
    assert f"]({site_course.PAGE}.md)" in intro
    assert "solutions are in `solutions/`" not in intro and "not among what you get" in intro
    for command, _ in site_course.STEPS[1:]:
        assert command in intro  # the same course folder, the same commands


def test_the_readmes_take_the_course_section_shows_the_pages_steps():
    import re
    import sys

    from twolink_edu import __version__
    from twolink_edu.book import site_course

    sys.path.insert(0, str(ROOT / "tests"))
    from test_readme import readme_commands

    readme = (ROOT / "README.md").read_text()
    section = re.search(r"## Take the course\n(.*?)\n## ", readme, flags=re.S).group(1)
    assert readme_commands(section) == site_course.STEPS
    assert f"twolink_edu-{__version__}-py3-none-any.whl" in section  # the wheel's name, as built now
