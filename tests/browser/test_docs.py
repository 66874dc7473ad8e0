"""The built documentation site renders in Chromium: its index, one API page and one notebook chapter.

It uses the suite's headless Chromium (Debian's at ``MPCC_CHROMIUM`` or /usr/bin/chromium, from
``conftest.py``); pages are opened as file:// URLs, no server.  CI builds the site (``make docs``) before the browser
suite; without ``docs/_build/html`` the tests skip and say so.
"""

from __future__ import annotations

import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SITE = ROOT / "docs" / "_build" / "html"

pytestmark = pytest.mark.skipif(not (SITE / "index.html").is_file(),
                                reason=f"the documentation site is not built ({SITE} has no index.html): run `make docs`")


@pytest.fixture(scope="module")
def docs_page(browser):
    # the session's Chromium (tests/browser/conftest.py): one Playwright per process
    context = browser.new_context(viewport={"width": 1280, "height": 1000})
    context.set_default_timeout(30_000)
    # no network: the site must render from its own files
    context.route("http://*/**", lambda route: route.abort())
    context.route("https://*/**", lambda route: route.abort())
    page = context.new_page()
    errors = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.errors = errors
    try:
        yield page
    finally:
        context.close()


def _open(page, relpath):
    path = SITE / relpath
    assert path.is_file(), f"{relpath} is not in the built site"
    page.errors.clear()
    page.goto(path.as_uri(), wait_until="load")
    page.wait_for_function("Array.from(document.images).every(i => i.complete)")
    return page


def _images(page):
    """(src, naturalWidth, naturalHeight) of every <img> of the page's main content and of the page."""
    return page.evaluate("Array.from(document.images).map(i => [i.getAttribute('src'), i.naturalWidth, i.naturalHeight])")


def _check_no_missing_image(page):
    images = _images(page)
    missing = [src for src, w, h in images if not (w > 0 and h > 0)]
    assert not missing, f"images that did not load on {page.url}: {missing}"
    return images


def _chapter():
    chapters = sorted((SITE / "notebooks").glob("*.html"))
    assert chapters, "no notebook chapter in the built site"
    return chapters[0].relative_to(SITE)


def test_index_renders(docs_page):
    page = _open(docs_page, "index.html")
    assert "mpcc" in page.title()
    assert page.locator("h1").first.inner_text().startswith("mpcc")
    nav = page.locator("a.reference.internal, nav a").all_inner_texts()
    assert any("API reference" in t for t in nav), nav
    _check_no_missing_image(page)


def test_api_page_renders(docs_page):
    page = _open(docs_page, "api/generated/mpcc.simulate_mpcc.html")
    assert "mpcc.simulate_mpcc" in page.title()
    sig = page.locator("dt.sig").first
    assert "simulate_mpcc" in sig.inner_text()
    body = page.locator("dl.py.function").first.inner_text()
    assert "Parameters" in body and "Returns" in body, body[:500]
    _check_no_missing_image(page)


def test_notebook_chapter_renders_with_figures(docs_page):
    rel = _chapter()
    page = _open(docs_page, str(rel))
    title = page.title()
    assert title.split("—")[0].strip() and "mpcc" in title, title
    images = _check_no_missing_image(page)
    figures = [(src, w, h) for src, w, h in images if src and "_images/" in src]
    assert figures, f"{rel} shows no figure (images: {images})"
    assert all(w >= 100 and h >= 100 for _, w, h in figures), figures
    # the figures are outputs of the executed notebook, inside a cell output
    assert page.locator(".cell_output img").count() >= 1


def test_theory_page_renders_its_figures(docs_page):
    page = _open(docs_page, "theory.html")
    assert "Where the theory breaks" in page.title()
    images = _check_no_missing_image(page)
    assert len([i for i in images if i[0] and "_images/" in i[0]]) >= 5, images
