"""The print edition: the built web site printed by Chromium into one PDF, offline.

:func:`print_site` serves a site :func:`~twolink_edu.book.site.build` made on 127.0.0.1 and opens each chapter in
Chromium (Playwright), where MathJax typesets it and each animation's script shows its first frame. The chapters'
articles, typeset and without their scripts, then go into one print document after a title and a contents page, with
the site's stylesheets and :data:`PRINT_CSS` (the site's own print rules, also in its ``twolink.css``). Chromium
prints it once to find the page where each chapter starts (the PDF's outline says), writes those numbers into the
contents, and prints it again: one tagged PDF (its figures' ``alt`` text carried), with the chapters in its outline
and a page number in each page's footer. Nothing is fetched from the network.
"""

from __future__ import annotations

import contextlib
import functools
import html
import http.server
import io
import re
import shutil
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

from twolink_edu.files import locked, write_owned

PDF_NAMES = {True: "twolink-edu-quick.pdf", False: "twolink-edu.pdf"}
"""The PDF's name in the site's folder, by edition (quick or not)."""
SCALE = 0.8
"""The print's scale: the site's 16 px text as 9.6 pt, and an output line of 120 characters (at 0.72 em) across the
page."""
PAGE = {"format": "A4", "margin": {"top": "15mm", "bottom": "16mm", "left": "12mm", "right": "12mm"}, "scale": SCALE}
CONTENT_WIDTH = int((210 - 2 * 12) / 25.4 * 96 / SCALE)
"""The width of an A4 page's content box between its margins, in CSS pixels at :data:`SCALE`: what print lays out
into."""
FOOTER = (
    '<div style="width: 100%; font-size: 8pt; color: #555; text-align: center; font-family: sans-serif;">'
    '<span class="pageNumber"></span> / <span class="totalPages"></span></div>'
)
WIDER = "in print, wider than the page:"
"""How the build names, on its standard error, what the print layout lets run past the page."""
CHAPTER = re.compile(r"^(\d\d|A\d)_\w+\.html$")

PRINT_CSS = """
@media print {
  /* the page's frame: the site's header, sidebars, footers and links between pages */
  .bd-header, .bd-sidebar-primary, .bd-sidebar-secondary, .bd-header-article, .bd-footer, .bd-footer-article,
  .prev-next-area, .skip-link, .search-button-field, .chapter-links, .headerlink, .anim-controls,
  #pst-back-to-top { display: none !important; }
  .bd-main .bd-content .bd-article-container, .bd-page-width, .bd-article p, .bd-article li { max-width: 100%; }
  /* output wraps at the page's edge instead of scrolling; a block, a figure, an equation, a table row stays whole */
  div.cell_output pre, div.output pre, div.highlight pre {
    white-space: pre-wrap; overflow-wrap: anywhere; overflow: visible; background: none; font-size: 0.72em;
  }
  div.cell_input, div.cell_output pre, div.output pre, div.cell_output img, figure, .animation, tr,
  mjx-container[display="true"] { break-inside: avoid; }
  mjx-container[display="true"] { overflow: visible; background: none; }
  /* MathJax's glyphs are filled, their stroke of width 0: a PDF draws a width of 0 as a hairline, thickening them */
  mjx-container[jax="SVG"] [stroke-width="0"] { stroke: none; }
  mjx-container[display="true"] > svg { max-width: 100%; height: auto; }
  div.cell_output img, .animation img { max-width: 100%; height: auto; }
  /* line-height 1.2: at the theme's 1.15 Chromium writes a heading's words twice into the PDF's outline */
  h1, h2, h3, h4, h5, h6 { break-after: avoid; line-height: 1.2; }
  /* a table's columns of code (a module's path, breaking anywhere) keep a width to show it in; its headers' words
     stay whole */
  td, th { min-width: 3em; overflow-wrap: break-word; }
  th, th code { overflow-wrap: normal !important; }
  td:has(code) { min-width: 10em; }
  a { color: inherit; }
}
"""
_DOC_CSS = """
.print-chapter { break-before: page; }
.print-cover { margin-top: 30%; }
.print-contents ol { list-style: none; padding: 0; }
.print-contents li { display: flex; gap: 0.5em; margin: 0.35em 0; }
.print-contents li a { text-decoration: none; }
.print-contents li .dots { flex: 1; border-bottom: 1px dotted #888; margin-bottom: 0.3em; }
body { margin: 0; }
"""

EXTRACT = """([stem, stems]) => {
    const article = document.querySelector('article.bd-article') || document.querySelector('article');
    const copy = article.cloneNode(true);
    copy.querySelectorAll('script, .headerlink').forEach(e => e.remove());
    copy.querySelectorAll('[id]').forEach(e => { if (!e.closest('svg')) e.id = stem + '--' + e.id; });
    copy.querySelectorAll('a[href]').forEach(a => {
        const href = a.getAttribute('href');
        if (/^[a-z][a-z0-9+.-]*:/i.test(href)) return;  // a web address: kept
        const cut = href.indexOf('#');
        const file = (cut < 0 ? href : href.slice(0, cut)).replace(/^[.][/]/, '');
        const place = cut < 0 ? '' : href.slice(cut + 1);
        const to = file ? file.replace(/[.]html$/, '') : stem;
        if (stems.includes(to)) a.setAttribute('href', '#' + to + (place ? '--' + place : ''));
        else a.removeAttribute('href');  // a file of the site that is not in print: its words stay
    });
    const h1 = copy.querySelector('h1');
    const styles = [...document.querySelectorAll('head style[id^="MJX"]')].map(s => [s.id, s.outerHTML]);
    const cache = document.getElementById('MJX-SVG-global-cache');
    return {title: h1 ? h1.textContent.trim() : document.title, html: copy.innerHTML,
            cache: cache ? cache.outerHTML : '', styles: styles,
            sheets: [...document.querySelectorAll('link[rel="stylesheet"]')].map(l => l.getAttribute('href'))};
}"""
"""A typeset chapter page's article, its scripts left out (an animation's first frame is in its img by then), its
ids made unique in the book (``stem--id``) and its links kept inside the PDF: to a chapter (or a place in one) an
internal link, to anything else of the site (a notebook, a code page) none; with MathJax's styles and glyph cache
and the page's stylesheets."""
TYPESET = "() => (window.MathJax && MathJax.startup) ? MathJax.startup.promise.then(() => true) : true"
OVERFLOWS = """(width) => [...document.querySelectorAll('pre, mjx-container, img, table, svg')]
    .filter(e => { const box = e.getBoundingClientRect();
                   return box.width > 0 && (box.left < -1 || box.right > width + 1
                                            || (e.tagName === 'PRE' && e.scrollWidth > e.clientWidth + 1)); })
    .map(e => e.tagName.toLowerCase() + ' in ' + (e.closest('section.print-chapter') || {}).id + ': '
              + (e.getAttribute('alt') || e.textContent || '').slice(0, 60))"""
"""What runs past the page's content box in the print layout (laid out at its width): pre, maths, images, tables."""
NUMBERS = (
    "(pages) => document.querySelectorAll('.page-of').forEach(s => s.textContent = pages[s.dataset.chapter] ?? '')"  # noqa: E501
)
"""The contents' page numbers written in, from ``{stem: first page}``."""


class PrintError(RuntimeError):
    """What printing the site needs is missing, or the folder holds no site to print."""


def chromium() -> str:
    """The path of the system's Chromium, with Playwright to drive it and pypdf to read the PDF's outline; a
    one-line :class:`PrintError` if one is missing."""
    import importlib.util

    missing = [name for name in ("playwright", "pypdf") if importlib.util.find_spec(name) is None]
    if missing:
        raise PrintError(f"printing the book needs {' and '.join(missing)}: pip install 'twolink-edu[site]'")
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        raise PrintError("printing the book needs Chromium: install it (apt-get install chromium), or leave out --pdf")
    return path


def chapter_pages(site_dir: Path) -> list[str]:
    """The chapters' pages in the site, in reading order (``NN_slug.html``, then the appendices ``AN_slug.html``)."""
    found = sorted(p.name for p in site_dir.glob("*.html") if CHAPTER.match(p.name))
    return [n for n in found if n[0].isdigit()] + [n for n in found if not n[0].isdigit()]


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args) -> None:
        pass


@contextlib.contextmanager
def served(folder: Path) -> Iterator[str]:
    """``folder`` served on 127.0.0.1 (a free port) while the block runs; its address."""
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_Quiet, directory=str(folder)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()


def _offline(base: str, route) -> None:
    url = route.request.url
    if url.startswith(base) or url.split(":", 1)[0] in ("about", "data", "blob"):
        route.continue_()
    else:
        route.abort()


def _document(title: str, chapters: list[tuple[str, dict]], pages: dict[str, int] | None = None) -> str:
    """The print document: a title, the contents (each chapter's first page, once known), then every chapter."""
    first = chapters[0][1] if chapters else {"sheets": []}
    sheets = "".join(f'<link rel="stylesheet" href="{html.escape(s)}">' for s in first["sheets"])
    styles = "".join(dict(s for _, c in chapters for s in c["styles"]).values())
    items = "".join(
        f'<li><a href="#{stem}">{html.escape(c["title"])}</a><span class="dots"></span>'
        f'<span class="page-of" data-chapter="{stem}">{(pages or {}).get(stem, "")}</span></li>'
        for stem, c in chapters
    )
    body = "".join(
        f'<section class="print-chapter" id="{stem}"><article class="bd-article" role="main">'
        f"{c['cache']}{c['html']}</article></section>"
        for stem, c in chapters
    )
    return (
        f'<!DOCTYPE html><html lang="en" data-theme="light" data-mode="light"><head><meta charset="utf-8">'
        f"<title>{html.escape(title)}</title>{sheets}{styles}<style>{PRINT_CSS}{_DOC_CSS}</style></head>"
        f'<body><main class="bd-content"><section class="print-cover"><h1>{html.escape(title)}</h1>'
        f"<p>The print edition of the book's web site: every chapter as it ran.</p></section>"
        f'<nav class="print-contents print-chapter" aria-label="Contents"><h2>Contents</h2><ol>{items}</ol></nav>'
        f"{body}</main></body></html>"
    )


def _squeezed(text: str) -> str:
    return "".join(text.split())


def _chapter_starts(pdf: bytes, titles: dict[str, str]) -> dict[str, int]:
    """The page (from 1) on which each chapter starts, from the PDF's outline: ``{stem: page}``."""
    from pypdf import PdfReader

    reader = PdfReader(io.BytesIO(pdf))
    starts: dict[str, int] = {}

    def walk(items) -> None:
        for item in items:
            if isinstance(item, list):
                walk(item)
                continue
            for stem, title in titles.items():  # Chromium may drop the space where a heading's line breaks
                if stem not in starts and _squeezed(item.title) == _squeezed(title):
                    starts[stem] = reader.get_destination_page_number(item) + 1

    walk(reader.outline)
    return starts


def render(site_dir: str | Path, title: str, browser=None) -> dict:
    """Print the site in ``site_dir`` into one PDF; ``{"pdf": bytes, "pages": {stem: first page}, "overflows": [...],
    "seconds": s}``. ``overflows``: what the print layout lets run past the page's content box (nothing, normally).

    ``browser``: a Playwright Chromium browser to use (the tests' own); by default the system's Chromium is started.
    """
    site_dir = Path(site_dir)
    names = chapter_pages(site_dir)
    if not names:
        raise PrintError(f"no chapters (NN_slug.html) in {site_dir}: build the site first (twolink-edu book build)")
    start = time.perf_counter()
    with contextlib.ExitStack() as stack:
        base = stack.enter_context(served(site_dir))
        if browser is None:
            path = chromium()
            from playwright.sync_api import sync_playwright

            p = stack.enter_context(sync_playwright())
            browser = p.chromium.launch(executable_path=path, args=["--no-sandbox"])
            stack.callback(browser.close)
        context = browser.new_context(viewport={"width": 1280, "height": 900})
        stack.callback(context.close)
        context.route("**/*", functools.partial(_offline, base))
        page = context.new_page()
        chapters = []
        stems = [name.removesuffix(".html") for name in names]
        for stem in stems:
            page.goto(f"{base}{stem}.html", wait_until="load")
            page.evaluate(TYPESET)
            chapters.append((stem, page.evaluate(EXTRACT, [stem, stems])))
        doc = _document(title, chapters)
        served_doc = {"body": doc, "content_type": "text/html; charset=utf-8"}
        context.route(base + "print.html", lambda route: route.fulfill(**served_doc))
        page.goto(base + "print.html", wait_until="load")
        page.set_viewport_size({"width": CONTENT_WIDTH, "height": 900})
        page.emulate_media(media="print")
        overflows = page.evaluate(OVERFLOWS, CONTENT_WIDTH)
        options = {**PAGE, "print_background": True, "outline": True, "tagged": True, "display_header_footer": True,
                   "header_template": "<span></span>", "footer_template": FOOTER}  # fmt: skip
        titles = {stem: c["title"] for stem, c in chapters}
        starts = _chapter_starts(page.pdf(**options), titles)
        page.evaluate(NUMBERS, starts)  # the contents' length is the same: no page moves
        pdf = page.pdf(**options)
    return {"pdf": pdf, "pages": starts, "overflows": overflows, "seconds": time.perf_counter() - start}


def write_into(folder: str | Path, quick: bool, title: str, browser=None, owned: bool = True) -> Path:
    """Print the site in ``folder`` into :data:`PDF_NAMES` beside its pages; returns the PDF's path.

    ``owned``: written as the site's own file (:func:`~twolink_edu.files.write_owned`: its marker records it, and a
    file of that name someone else put there is refused), under the site's lock; otherwise (a site being staged, whose
    marker is written when it is put in place) written as it is.
    """
    folder = Path(folder)
    name = PDF_NAMES[quick]
    with locked(folder, "--out folder") if owned else contextlib.nullcontext():
        printed = render(folder, title, browser=browser)
        for what in printed["overflows"][:5]:
            print(f"{WIDER} {what}", file=sys.stderr)
        if owned:
            path = write_owned(folder, name, lambda f: f.write(printed["pdf"]))
        else:
            path = folder / name
            path.write_bytes(printed["pdf"])
    print(f"printed {len(printed['pages'])} chapters into {name} in {printed['seconds']:.0f} s", file=sys.stderr)
    return path
