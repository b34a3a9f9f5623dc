"""The static HTML edition: built by the README's ``twolink-edu book build`` with ``--quick``, opened in Chromium
with no network.

Every page loads without console errors or failed requests, with nothing fetched from outside the
site; its maths is typeset; its figures have loaded; the chapter navigation reaches every chapter;
an animation plays.  Screenshots of three pages go to a folder the test prints.  ``TWOLINK_EDU_SITE=DIR`` checks
the site in ``DIR`` instead (the full edition, say).  Needs Chromium
(``apt-get install chromium``; CI installs it): without it the test is skipped, unless
``TWOLINK_EDU_REQUIRE_BROWSER=1`` (as in CI) makes that a failure.
"""

from __future__ import annotations

import functools
import http.server
import os
import shutil
import sys
import threading
from pathlib import Path

import pytest
from newcomer import COMMAND_SECONDS, run_in

from twolink_edu.book.site import TITLE, chapters
from twolink_edu.book.site_pdf import PDF_NAMES, WIDER, render

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
if not CHROMIUM and os.environ.get("TWOLINK_EDU_REQUIRE_BROWSER"):
    raise RuntimeError("the browser test needs Chromium: apt-get install chromium")
pytestmark = [
    pytest.mark.skipif(not CHROMIUM, reason="Chromium is not installed (apt-get install chromium)"),
    pytest.mark.slow(seconds=300),  # the build (and its print), then the browser
    pytest.mark.timeout(3 * COMMAND_SECONDS),  # the build (its own limit: one command's) and the browser's start
]


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args) -> None:
        pass


BUILD = "twolink-edu book build --pdf --quick"
"""The README's command for the web edition and its print edition, with ``--quick`` as the README allows; the README
test leaves it to us (and its command without ``--pdf``, which builds the same site)."""
BUILT: dict[str, str] = {}
"""What the build said on its standard error (``log``), when the site was built here."""


def build_as_the_readme_says(checkout: Path) -> Path:
    """Run :data:`BUILD` as written, in a shell in ``checkout`` in this environment; the site's index."""
    out = run_in(Path(sys.prefix), ["bash", "-c", BUILD], checkout)  # --quick alone makes it quick
    assert out.returncode == 0, f"`{BUILD}` exited with {out.returncode}:\n{out.stdout[-2000:]}{out.stderr[-3000:]}"
    BUILT["log"] = out.stderr
    print(*[line for line in out.stderr.splitlines() if line.startswith("printed ")])  # how long the print took
    return checkout / "site-quick" / "index.html"


@pytest.fixture(scope="module")
def site(fresh_checkout):
    """The quick edition, built by :data:`BUILD` in a fresh copy of the checkout, or the site ``TWOLINK_EDU_SITE``
    names; served on 127.0.0.1."""
    if os.environ.get("TWOLINK_EDU_SITE"):  # check an edition built before, e.g. the full one
        index = Path(os.environ["TWOLINK_EDU_SITE"]) / "index.html"
        assert index.is_file(), f"no site at {index.parent}"
    else:
        index = build_as_the_readme_says(fresh_checkout)
    out = index.parent
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_QuietHandler, directory=out))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield index.parent, f"http://127.0.0.1:{server.server_address[1]}/"
    server.shutdown()
    server.server_close()


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        chromium = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        yield chromium
        chromium.close()


class Visit:
    """A page of the site opened in a fresh context whose every request outside the site is refused and noted."""

    def __init__(self, browser, base: str) -> None:
        self.base, self.outside, self.failed, self.errors = base, [], [], []
        self.context = browser.new_context(viewport={"width": 1280, "height": 900})
        self.context.route("**/*", self._route)
        self.page = self.context.new_page()
        self.page.on("console", lambda m: m.type == "error" and self.errors.append(m.text))
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.on("requestfailed", lambda r: r.url.startswith("http") and self.failed.append(r.url))

    def _route(self, route) -> None:
        url = route.request.url
        if url.startswith(self.base) or url.split(":", 1)[0] in ("about", "data", "blob"):  # not the network
            route.continue_()
        else:
            self.outside.append(route.request.url)
            route.abort()

    def open(self, name: str):
        self.page.goto(self.base + name, wait_until="load")
        typeset = "() => (window.MathJax && MathJax.startup) ? MathJax.startup.promise.then(() => true) : true"
        self.page.evaluate(typeset)  # wait until MathJax has typeset the page
        return self.page

    def close(self) -> None:
        self.context.close()

    def __enter__(self) -> Visit:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


PAGES = ["index.html", *[f"{p.stem}.html" for p in chapters(ROOT / "book")]]
PROJECT = ["course.html", "readme.html"]
"""After the chapters: the Take the course page, then the course's README."""
CLIPPED = """() => [...document.querySelectorAll('div.cell_output pre, div.output pre')]
    .filter(p => p.scrollWidth > p.clientWidth + 1 && getComputedStyle(p).overflowX !== 'auto'
                 && getComputedStyle(p).overflowX !== 'scroll')
    .map(p => p.innerText.slice(0, 80))"""
LINKS = """() => [...document.querySelectorAll('.chapter-links a')]
    .map(a => [a.className, a.getAttribute('href'), a.href])"""
PROSE = """() => {
    const article = document.querySelector('article') || document.body;
    const copy = article.cloneNode(true);
    const skip = 'pre, code, .cell_output, .output, script, style, mjx-container, .math';
    copy.querySelectorAll(skip).forEach(e => e.remove());
    return copy.innerText;
}"""


@pytest.mark.parametrize("name", [*PAGES, *PROJECT])
def test_every_page_loads_offline_with_its_maths_typeset_and_its_figures(site, browser, name):
    _, base = site
    with Visit(browser, base) as visit:
        page = visit.open(name)
        assert not visit.outside, f"{name} asked the network for {visit.outside[:3]}"
        assert not visit.failed, f"{name}: requests failed: {visit.failed[:3]}"
        assert not visit.errors, f"{name}: console errors: {visit.errors[:3]}"
        broken = page.evaluate("() => [...document.images].filter(i => !i.complete || !i.naturalWidth).map(i => i.src)")
        assert not broken, f"{name}: images that did not load: {broken[:3]}"
        prose = page.evaluate(PROSE)
        for raw in ("$", "\\(", "\\["):
            assert raw not in prose, (
                f"{name}: maths left untypeset near {prose[max(0, prose.find(raw) - 60) :][:120]!r}"
            )
        if page.locator(".math").count():
            assert page.locator("mjx-container").count(), f"{name}: MathJax typeset nothing"
        clipped = page.evaluate(CLIPPED)
        assert not clipped, f"{name}: output blocks run past the column (scroll or wrap them): {clipped[:2]}"


def test_the_navigation_reaches_every_chapter_in_order(site, browser):
    _, base = site
    with Visit(browser, base) as visit:
        page = visit.open("index.html")
        sidebar = page.evaluate("() => [...document.querySelectorAll('nav.bd-links a')].map(a => a.href)")
        assert [href.rsplit("/", 1)[-1] for href in sidebar] == [*PAGES[1:], *PROJECT]  # the README last
        page = visit.open(PAGES[1])
        seen = [PAGES[1]]
        while page.locator("a.right-next").count():
            page.locator("a.right-next").first.click()
            page.wait_for_load_state("load")
            seen.append(page.url.rsplit("/", 1)[-1].split("#")[0])
        assert seen == [*PAGES[1:], *PROJECT]
        assert "Quick start" in page.locator("article").inner_text()  # the course's README, the chapters' reference


def test_an_animation_plays_and_three_pages_are_photographed(site, browser):
    root, base = site
    shots = root.parent / "screenshots"
    shots.mkdir(exist_ok=True)
    with Visit(browser, base) as visit:
        page = visit.open("05_ddpg.html")
        frame = page.locator(".animation img").first
        first = frame.get_attribute("src")
        page.locator('.animation button[title="Play"]').first.click()
        page.wait_for_timeout(1500)
        assert frame.get_attribute("src") != first, "the animation did not move on after Play"
        assert not visit.errors, visit.errors[:3]
        views = {  # page -> what to scroll to first: the contents, the Lagrangian's equations, an animation
            "index.html": None,
            "03_physical_arm.html": "h2:has-text('The equations of motion')",
            "05_ddpg.html": ".animation",
        }
        for name, where in views.items():
            page = visit.open(name)
            if where:
                page.locator(where).first.scroll_into_view_if_needed()
            page.screenshot(path=str(shots / name.replace(".html", ".png")), full_page=False)
    print(f"screenshots of the edition at {root}: {shots}")
    assert len(list(shots.glob("*.png"))) == 3


def test_an_explorer_shows_its_first_frame_and_says_it_needs_a_kernel(site, browser):
    _, base = site
    with Visit(browser, base) as visit:
        page = visit.open("01_two_link_arm.html")
        note = page.locator(".widget-note")
        assert note.count() >= 1 and "live kernel" in note.first.inner_text()
        frame = page.locator(".cell_output:has(.widget-caption) img").first
        assert frame.evaluate("i => i.complete && i.naturalWidth > 0")
        assert frame.get_attribute("alt").startswith("Figure"), "an explorer's frame says what it shows"


def test_each_chapters_links_lead_to_its_notebook_exercise_and_code(site, browser):
    """The line at the top of each chapter leads to files in the site: the notebook, the exercise's zip (with the
    tests its checks read), each source file's page, and each printed function's anchor in it."""
    import json
    import zipfile

    root, base = site
    with Visit(browser, base) as visit:
        for name in PAGES[1:]:
            page = visit.open(name)
            links = page.evaluate(LINKS)
            kinds = {kind for kind, _, _ in links}
            assert {"chapter-notebook", "chapter-code"} <= kinds, f"{name}: {links[:3]}"
            has_exercise = (ROOT / "exercises" / name.removesuffix(".html")).is_dir()
            assert ("chapter-exercise" in kinds) == has_exercise, name
            for kind, href, url in links:
                assert not href.startswith("#") and url.startswith(base), f"{name}: {href} leads nowhere"
                answer = visit.context.request.get(url.split("#")[0])
                assert answer.ok, f"{name}: {href} answers {answer.status}"
                target = root / url[len(base) :].split("#")[0]
                if kind == "chapter-notebook":
                    assert json.loads(target.read_text())["cells"]
                elif kind == "chapter-exercise":
                    files = zipfile.ZipFile(target).namelist()
                    stem = name.removesuffix(".html")
                    assert f"{stem}/{stem}.ipynb" in files and any(f.startswith(f"{stem}/tests/") for f in files)
                elif kind == "chapter-shown":
                    assert f'id="{url.split("#")[1]}"' in answer.text(), f"{name}: no anchor for {href}"


def test_chapter_10s_tables_are_tables(site, browser):
    """The tables of every curve and of the verdicts are displayed as Markdown, and the page shows them as tables."""
    _, base = site
    with Visit(browser, base) as visit:
        page = visit.open("10_what_holds_up.html")
        headers = page.evaluate("() => [...document.querySelectorAll('.cell_output table th')].map(t => t.innerText)")
        assert "curve" in headers and "claim" in headers, headers[:10]


ACCEPTED = {
    "region": "the theme's primary sidebar opens with the site's title and its search button in a plain <div>, "
    "outside every landmark (pydata-sphinx-theme's layout); the chapters' own content is inside <main>",
}
"""Moderate or minor axe-core findings left, each with the reason; a new kind of finding fails the test."""


def _every_page(root: Path) -> list[str]:
    """Every HTML page of the site (chapters, index, README, code pages, search), as paths under it."""
    return sorted(p.relative_to(root).as_posix() for p in root.rglob("*.html") if "_static" not in p.parts)


def test_every_page_passes_an_accessibility_audit_with_no_critical_or_serious_finding(site, browser):
    """axe-core (WCAG 2.1 A and AA rules, and its best practices) on every page: nothing critical or serious; what
    is moderate or minor is a kind listed in :data:`ACCEPTED` with its reason."""
    from axe_playwright_python.sync_playwright import Axe

    root, base = site
    axe, found = Axe(), {}
    options = {"runOnly": {"type": "tag", "values": ["wcag2a", "wcag2aa", "wcag21a", "wcag21aa", "best-practice"]}}
    with Visit(browser, base) as visit:
        for name in _every_page(root):
            page = visit.open(name)
            for v in axe.run(page, options=options).response["violations"]:
                where = f"{name} ({len(v['nodes'])} nodes, e.g. {v['nodes'][0]['target']})"
                found.setdefault((v["id"], v["impact"]), []).append(where)
    print("axe-core findings:", {k: len(v) for k, v in found.items()} or "none")
    severe = {k: v[:3] for k, v in found.items() if k[1] in ("critical", "serious")}
    assert not severe, f"critical or serious accessibility findings: {severe}"
    unexplained = {k: v[:3] for k, v in found.items() if k[0] not in ACCEPTED}
    assert not unexplained, f"findings with no reason in ACCEPTED: {unexplained}"


FOCUS = """() => { const e = document.activeElement; const s = getComputedStyle(e);
    return [e.tagName, e.getAttribute('aria-label') || e.getAttribute('title') || e.innerText.slice(0, 40),
            s.outlineStyle !== 'none' && parseFloat(s.outlineWidth) > 0 || s.boxShadow !== 'none']; }"""


def test_a_chapter_is_used_by_keyboard_alone_with_the_focus_always_visible(site, browser):
    """Tab from the top of a chapter reaches the next chapter's link and an animation's Play button, each focused
    element visibly marked; Enter on Play plays the animation."""
    _, base = site
    with Visit(browser, base) as visit:
        page = visit.open("05_ddpg.html")
        frame = page.locator(".animation img").first
        first, seen = frame.get_attribute("src"), []
        for _ in range(400):
            page.keyboard.press("Tab")
            tag, name, marked = page.evaluate(FOCUS)
            seen.append((tag, name))
            assert marked, f"the focus on {tag} {name!r} is not visible"
            if name == "Play":
                break
        assert ("BUTTON", "Play") in seen, f"Tab never reached the animation's Play button: {seen[-5:]}"
        page.keyboard.press("Enter")
        page.wait_for_timeout(1500)
        assert frame.get_attribute("src") != first, "Enter on Play did not play the animation"


MEASURE = """() => {
    const style = e => getComputedStyle(e);
    const cue = e => style(e).overflowX === 'auto' && style(e).backgroundImage.includes('gradient');
    const over = e => e.scrollWidth > e.clientWidth + 1;
    const pres = [...document.querySelectorAll('div.cell_output pre, div.output pre')];
    const longest = p => Math.max(...p.innerText.split('\\n').map(l => l.length));
    return {
        wrapping: pres.filter(p => getComputedStyle(p).whiteSpace !== 'pre').length,
        unfit: pres.filter(p => over(p) && longest(p) <= 120).map(p => p.innerText.split('\\n')[0].slice(0, 60)),
        uncued: [...pres, ...document.querySelectorAll('mjx-container[display="true"]')]
            .filter(e => over(e) && !cue(e)).map(e => e.tagName + ' ' + e.textContent.slice(0, 40)),
        tables: [...document.querySelectorAll('article table')].filter(t => t.getBoundingClientRect().width >
            t.closest('article').getBoundingClientRect().width + 1).map(t => t.innerText.slice(0, 40)),
    };
}"""


@pytest.mark.parametrize("width", [1280, 1920])
def test_every_chapter_reads_whole_at_a_laptops_width_and_a_wide_screens(site, browser, width):
    """No output line is wrapped by the page (the package prints lines of up to 120 characters): each fits the
    column, and a block or display equation wider than the column scrolls with a visible cue; tables fit."""
    _, base = site
    with Visit(browser, base) as visit:
        visit.page.set_viewport_size({"width": width, "height": 900})
        for name in PAGES[1:]:
            found = visit.open(name).evaluate(MEASURE)
            assert found["wrapping"] == 0, f"{name} at {width} px: output blocks that wrap their lines"
            assert not found["unfit"], f"{name} at {width} px: lines of at most 120 characters scroll: {found['unfit']}"
            assert not found["uncued"], f"{name} at {width} px: blocks that scroll with no cue: {found['uncued'][:3]}"
            assert not found["tables"], f"{name} at {width} px: tables wider than the column: {found['tables'][:3]}"


def test_the_course_page_leads_only_to_what_the_site_holds(site, browser):
    """Built without a repository (the checkout's pyproject.toml names none), the Take the course page links nothing
    outside the site and says where to get the course; the landing page and every chapter with an exercise link it."""
    _, base = site
    with Visit(browser, base) as visit:
        page = visit.open("course.html")
        text = page.locator("article").inner_text()
        assert "ask your instructor for the course" in text and "twolink-edu exercises --into" in text
        hrefs = page.evaluate("() => [...document.querySelectorAll('article a')].map(a => a.href)")
        assert all(h.startswith(base) for h in hrefs), [h for h in hrefs if not h.startswith(base)]
        for href in {h.split("#")[0] for h in hrefs}:
            assert visit.context.request.get(href).ok, href
        page = visit.open("index.html")
        assert page.locator('article a[href="course.html"]').count()
        page = visit.open("05_ddpg.html")
        assert page.locator('.chapter-links a.chapter-course[href="course.html"]').count()


# --- the print edition -------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def printed(site, browser):
    """The print edition's PDF (bytes) and what its print layout let run past the page: the one the build wrote, or,
    for a site built before (``TWOLINK_EDU_SITE``), printed now."""
    root, _ = site
    if "log" in BUILT:
        path = root / PDF_NAMES[True]
        assert path.is_file(), f"`{BUILD}` wrote no {path.name}"
        wider = [line for line in BUILT["log"].splitlines() if line.startswith(WIDER)]
        return path.read_bytes(), wider
    done = render(root, TITLE, browser=browser)
    return done["pdf"], done["overflows"]


def _fonts(reader) -> list[tuple[str, bool]]:
    """``(name, embedded)`` of every font the PDF's pages use (a composite font by its descendant)."""
    found = {}
    for page in reader.pages:
        for font in (page.get("/Resources", {}).get("/Font") or {}).values():
            font = font.get_object()
            face = font["/DescendantFonts"][0].get_object() if "/DescendantFonts" in font else font
            descriptor = face.get("/FontDescriptor")
            descriptor = descriptor.get_object() if descriptor is not None else {}
            embedded = any(k in descriptor for k in ("/FontFile", "/FontFile2", "/FontFile3"))
            found[str(font.get("/BaseFont"))] = embedded or font.get("/Subtype") == "/Type3"
    return sorted(found.items())


def _alt_texts(reader) -> list[str]:
    """The ``/Alt`` of every element of the PDF's structure tree (what a screen reader says for a figure)."""
    from pypdf.generic import IndirectObject

    alts, todo, seen = [], [reader.trailer["/Root"].raw_get("/StructTreeRoot")], set()
    while todo:
        node = todo.pop()
        if isinstance(node, IndirectObject):
            if node.idnum in seen:
                continue
            seen.add(node.idnum)
            node = node.get_object()
        if isinstance(node, list):
            todo += list(node)  # its items as stored: indirect references stay references
        elif isinstance(node, dict):
            if "/Alt" in node:
                alts.append(str(node["/Alt"]))
            if "/K" in node:
                todo.append(node.raw_get("/K"))
    return alts


def _images_with_words(root: Path) -> list[str]:
    """The ``alt`` of every image with one in the chapters' articles, as the site's pages hold them."""
    import re

    found = []
    for name in PAGES[1:]:
        text = (root / name).read_text()
        found += re.findall(r'<img\b[^>]*\balt="([^"]+)', text[text.find("<article") : text.rfind("</article>")])
    return found


def test_the_print_edition_is_one_tagged_pdf_with_a_contents_page_and_every_chapter(site, printed):
    """One PDF: a contents page that gives each chapter's first page, as the outline does; every chapter in the
    outline in order; page numbers in the footers; its fonts embedded; tagged, with the figures' words as their
    ``/Alt`` (an animation's first frame included)."""
    import io

    from pypdf import PdfReader

    pdf, _ = printed
    root_dir, _ = site
    reader = PdfReader(io.BytesIO(pdf))
    n = len(reader.pages)
    print(f"the print edition: {n} pages, {len(pdf) / 1e6:.1f} MB")
    assert 60 <= n <= 600, n
    root = reader.trailer["/Root"]
    assert bool(root["/MarkInfo"]["/Marked"]) and "/StructTreeRoot" in root, "the PDF is not tagged"
    fonts = _fonts(reader)
    assert fonts and all(embedded for _, embedded in fonts), f"fonts not embedded: {[f for f, e in fonts if not e]}"
    titles = [json_title(ROOT / "book" / f"{p.stem}.ipynb") for p in chapters(ROOT / "book")]
    top = [(o.title, reader.get_destination_page_number(o) + 1) for o in reader.outline if not isinstance(o, list)]
    squeeze = lambda t: "".join(t.split())  # noqa: E731 -- Chromium may drop the space where a heading breaks
    found = [(t, page) for t, page in top if squeeze(t) in {squeeze(x) for x in titles}]
    assert [squeeze(t) for t, _ in found] == [squeeze(t) for t in titles], top
    contents = squeeze(reader.pages[1].extract_text())
    for title, page in found:
        assert f"{squeeze(title)}{page}" in contents, f"the contents do not give page {page} for {title}"
    starts = [page for _, page in found]
    assert starts == sorted(starts) and starts[0] >= 3, starts  # after the title and the contents
    for number in (3, n // 2, n):
        assert f"{number} / {n}" in reader.pages[number - 1].extract_text(), f"no page number on page {number}"
    alts, images = _alt_texts(reader), _images_with_words(root_dir)
    assert len(alts) >= len(images) > 20, f"{len(alts)} /Alt in the PDF for {len(images)} images with an alt"
    assert any(a.startswith("Animation of the two-link arm") for a in alts), "an animation's first frame has no /Alt"


def json_title(notebook: Path) -> str:
    """A chapter's title: the first line of its first cell, the ``#`` left out."""
    import json

    first = "".join(json.loads(notebook.read_text())["cells"][0]["source"]).splitlines()[0]
    return first.lstrip("#").strip()


def test_nothing_in_the_print_edition_runs_past_the_page(printed):
    """In the print layout (the page's content width), no output block, equation, image or table is wider than the
    page: output wraps, figures and maths are scaled to fit."""
    _, wider = printed
    assert not wider, f"wider than the page in print: {wider[:5]}"


def test_the_print_layout_wraps_output_and_finds_what_would_be_cut(tmp_path, browser):
    """A two-chapter site: the output block (a notebook cell's) wraps in print; a block that does not wrap is found
    and named; each chapter starts on its page, the contents say which, and the PDF is written as the site's file."""
    import io

    from pypdf import PdfReader

    from twolink_edu.book.site_pdf import write_into
    from twolink_edu.files import check_replaceable, mark_made

    line = "x" * 400
    for stem, title, body in [
        ("00_a", "0 · A", f'<div class="cell_output"><pre>{line}</pre></div>'),
        ("A1_b", "A1 · B", f'<div class="plain"><pre>{line}</pre></div><p><a href="00_a.html#top">back</a></p>'),
    ]:
        article = f'<article class="bd-article"><section id="top"><h1>{title}</h1>{body}</section></article>'
        (tmp_path / "site").mkdir(exist_ok=True)
        head = '<head><meta charset="utf-8"></head>'
        (tmp_path / "site" / f"{stem}.html").write_text(f"<html>{head}<body>{article}</body></html>")
    done = render(tmp_path / "site", "A book", browser=browser)
    assert done["pages"] == {"00_a": 3, "A1_b": 4}
    assert [w.split(":")[0] for w in done["overflows"]] == ["pre in A1_b"], done["overflows"]
    reader = PdfReader(io.BytesIO(done["pdf"]))
    contents = "".join(reader.pages[1].extract_text().split())
    assert len(reader.pages) == 4 and "0·A3" in contents and "A1·B4" in contents, contents
    site = tmp_path / "site"
    mark_made(site, "the book's web site")
    path = write_into(site, True, "A book", browser=browser)
    assert path == site / PDF_NAMES[True] and path.read_bytes()[:5] == b"%PDF-"
    check_replaceable(site, "the book's web site")  # the PDF is the site's own file: the next build replaces it
