"""The Voila dashboard of `make app`: the page loads, a run completes with progress, the slider redraws."""

from __future__ import annotations

import hashlib
import os
import pathlib
import re
import secrets
import subprocess
import sys
import time
import urllib.error
import urllib.request

import pytest

from _lab import RESULTS, ROOT, STDERR, free_port, stop_group
from test_panels import wait_until


class VoilaServer:
    """`make app`'s command line (``voila app/dashboard.ipynb --no-browser --port P --Voila.ip=127.0.0.1``)
    plus a token, isolated Jupyter dirs, MPCC_FAST=1, no MPLBACKEND, its own process group."""

    def __init__(self, tmp):
        self.tmp, self.port, self.token = pathlib.Path(tmp), free_port(), secrets.token_hex(16)
        self.proc = None

    @property
    def url(self):
        return f"http://127.0.0.1:{self.port}"

    def start(self, timeout=120):
        env = {k: v for k, v in os.environ.items() if k not in ("MPLBACKEND", "JUPYTER_PATH")}
        for name in ("JUPYTER_CONFIG_DIR", "JUPYTER_DATA_DIR", "JUPYTER_RUNTIME_DIR", "IPYTHONDIR",
                     "MPLCONFIGDIR"):
            d = self.tmp / name.lower()
            d.mkdir(parents=True, exist_ok=True)
            env[name] = str(d)
        env["MPCC_FAST"] = "1"
        voila = pathlib.Path(sys.prefix) / "bin" / "voila"
        cmd = [str(voila), "app/dashboard.ipynb", "--no-browser", f"--port={self.port}", "--Voila.ip=127.0.0.1",
               f"--Voila.token={self.token}"]
        self.log = open(self.tmp / "voila.log", "w")
        self.proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=self.log, stderr=subprocess.STDOUT,
                                     start_new_session=True)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"voila exited: {(self.tmp / 'voila.log').read_text()[-3000:]}")
            try:
                urllib.request.urlopen(f"{self.url}/?token={self.token}", timeout=60)
                return self
            except urllib.error.HTTPError:
                return self  # it answers
            except Exception:  # noqa: BLE001 -- not listening yet
                time.sleep(0.5)
        raise RuntimeError("voila did not answer")

    def stop(self):
        if self.proc is None:
            return
        stop_group(self.proc, timeout=15)
        self.log.close()


@pytest.fixture(scope="module")
def app_page(tmp_path_factory, context):
    server = VoilaServer(tmp_path_factory.mktemp("voila"))
    try:
        server.start()
        page = context.new_page()
        page.goto(f"{server.url}/?token={server.token}", timeout=180_000)
        page.locator("button.widget-button", has_text="run Algorithm 1").wait_for(timeout=180_000)
        yield page
        page.close()
    finally:
        server.stop()


def row(page, label, tag):
    return page.locator(".widget-inline-hbox").filter(
        has=page.locator("label.widget-label", has_text=re.compile(f"^{re.escape(label)}$"))).first.locator(tag).first


def img_hash(locator):
    return hashlib.sha256((locator.get_attribute("src") or "").encode()).hexdigest()


def test_dashboard_loads_runs_and_redraws(app_page):
    page = app_page
    assert "Model predictive coverage control" in page.inner_text("body")
    assert "import mpcc" not in page.inner_text("body"), "Voila shows no code"
    row(page, "region", "select").select_option("regular polygon")
    row(page, "density", "select").select_option("two bumps")
    row(page, "robot model", "select").select_option("unicycle")
    button = page.locator("button.widget-button").first
    button.click()
    wait_until(lambda: button.is_disabled() or page.locator(".jp-OutputArea-output img").count(), 30,
               "the run to start")
    wait_until(lambda: "M = 4, N = 12" in page.inner_text("body"), 300, "the run to complete")
    assert not button.is_disabled()
    bar = row(page, "progress", ".progress-bar")   # the run's progress, full at the end
    style = bar.get_attribute("style") or ""
    assert "100%" in style, style
    explorer_img = page.locator(".widget-output img").first
    wait_until(lambda: explorer_img.count() and explorer_img.get_attribute("src"), 60, "the explorer figure")
    before = img_hash(explorer_img)
    handle = row(page, "iteration k", ".noUi-handle")
    handle.focus()
    handle.press("ArrowLeft")
    wait_until(lambda: img_hash(page.locator(".widget-output img").first) != before, 60,
               "the explorer figure to be redrawn after the slider moved")
    text = page.inner_text("body")
    for bad in ("Traceback", "Error displaying widget", "Loading widget"):
        assert bad not in text
    assert page.locator(STDERR).count() == 0
    RESULTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(RESULTS / "app.png"), full_page=True)
