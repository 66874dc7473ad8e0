"""Fixtures of the browser suite: one JupyterLab server and one headless Chromium per session.

The server is started with `make lab`'s command line (``.venv/bin/jupyter lab
notebooks``) plus a free port on 127.0.0.1 and a token, with its own
JUPYTER_*/IPYTHONDIR/MPLCONFIGDIR, ``MPCC_FAST=1`` and WITHOUT the
``MPLBACKEND=Agg`` the unit tests set: its kernels must show inline figures.
It runs in its own process group, stopped in a ``finally`` also when a test fails.
"""

from __future__ import annotations

import os
import time

import pytest
from playwright.sync_api import sync_playwright

from _lab import CHROMIUM_ARGS, NOTEBOOKS, LabServer, NotebookPage, file_digest

CHROMIUM = os.environ.get("MPCC_CHROMIUM", "/usr/bin/chromium")


@pytest.fixture(scope="session")
def lab(tmp_path_factory):
    before = {p.name: file_digest(p) for p in NOTEBOOKS.glob("*.ipynb")}
    server = LabServer(tmp_path_factory.mktemp("jupyterlab"))
    try:
        server.start()
        yield server
    finally:
        server.stop()
    changed = [n for n, d in before.items() if (NOTEBOOKS / n).exists() and file_digest(NOTEBOOKS / n) != d]
    assert not changed, f"the browser run wrote into committed notebooks: {changed}"


@pytest.fixture(scope="session")
def browser():
    if not os.path.exists(CHROMIUM):
        pytest.fail(f"Chromium not found at {CHROMIUM} (set MPCC_CHROMIUM; Debian: apt-get install chromium)")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        try:
            yield b
        finally:
            b.close()


@pytest.fixture(scope="session")
def context(browser):
    ctx = browser.new_context(viewport={"width": 1280, "height": 1000})
    ctx.set_default_timeout(60_000)
    yield ctx
    ctx.close()


class Executed:
    """Notebooks opened and run once per session; interaction tests reuse the live page."""

    def __init__(self, lab, context):
        self.lab, self.context, self.pages, self.times = lab, context, {}, {}

    def __call__(self, name):
        if name not in self.pages:
            nb = NotebookPage(self.lab, self.context, name).open()
            t0 = time.monotonic()
            nb.run_all()
            self.times[name] = time.monotonic() - t0
            nb.screenshot()
            self.pages[name] = nb
        return self.pages[name]

    def release(self, name):
        nb = self.pages.pop(name, None)
        if nb is not None:
            nb.close()

    def close(self):
        for name in list(self.pages):
            self.release(name)


@pytest.fixture(scope="session")
def executed(lab, context):
    ex = Executed(lab, context)
    yield ex
    ex.close()
    if ex.times:
        print("\nRun All wall time per notebook: "
              + ", ".join(f"{n} {t:.0f} s" for n, t in ex.times.items()))
