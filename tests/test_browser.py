"""Real-browser test: headless Chromium loads index.html and one report (no console messages, DOM rendered,
screenshot not blank). Skipped only where no Chromium binary exists; CI installs it (.ci/run) and sets
``LQT_REQUIRE_BROWSER=1`` so that a missing browser fails there instead of skipping.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from lqt_verify.outputs.report import write_index, write_report
from lqt_verify.results import CheckResult
from lqt_verify.models import get_variant

pytestmark = pytest.mark.browser

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-extensions", "--disable-dev-shm-usage"]


def _chromium() -> str | None:
    for cand in ("/usr/bin/chromium", "chromium", "chromium-browser", "google-chrome"):
        path = cand if os.path.isabs(cand) and os.access(cand, os.X_OK) else shutil.which(cand)
        if path:
            return path
    return None


CHROMIUM = _chromium()


def _run(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    if CHROMIUM is None:
        if os.environ.get("LQT_REQUIRE_BROWSER"):
            pytest.fail("LQT_REQUIRE_BROWSER is set (CI) but Chromium is not installed")
        pytest.skip("Chromium is not installed (looked for /usr/bin/chromium and chromium on PATH)")
    profile = tmp_path / f"profile-{len(list(tmp_path.glob('profile-*')))}"
    cmd = [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", "--enable-logging=stderr", "--v=0", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def _console_messages(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if ":CONSOLE" in line]


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    v = get_variant("double-integrator")
    ok = CheckResult("b.ok", "a confirmed claim", "(9)", "confirmed")
    ok.measure("residual", 1e-15, 1e-9)
    bad = CheckResult("b.bad", "a refuted claim", "(8)", "refuted", reason="diverges",
                      details={"plots": [{"title": "ladder", "kind": "line", "x": [1, 2, 3],
                                          "series": {"J_c": [1.0, 2.0, 3.0]}}]})
    err = CheckResult("b.err", "a crashed check", "(7)", "error", reason="RuntimeError: boom")
    s = write_report(v, [ok, bad, err], out, command="pytest test_browser")
    write_index([s], out, command="pytest test_browser")
    return out, s


def test_console_detector_sees_errors(tmp_path):
    """The console grep used below must catch a page that does log an error."""
    page = tmp_path / "bad.html"
    page.write_text('<html><body><script>console.error("marker-42"); notDefined();</script></body></html>')
    res = _run(tmp_path, "--dump-dom", page.as_uri())
    msgs = _console_messages(res.stderr)
    assert any("marker-42" in m for m in msgs) and any("Uncaught" in m for m in msgs), res.stderr[-2000:]


@pytest.mark.parametrize("page", ["index.html", "report"])
def test_dom_and_no_console_messages(site, tmp_path, page):
    out, summary = site
    path = out / ("index.html" if page == "index.html" else summary.html)
    res = _run(tmp_path, "--dump-dom", path.as_uri())
    assert res.returncode == 0, res.stderr[-2000:]
    assert _console_messages(res.stderr) == []
    dom = res.stdout
    if page == "index.html":
        assert 'id="matrix"' in dom and summary.html in dom
    else:
        assert 'id="verdict-table"' in dom and dom.count("<svg") >= 3
        assert dom.count('class="verdict-row"') == 3


def test_screenshot_not_blank(site, tmp_path):
    import matplotlib.image as mpimg

    out, summary = site
    shot = tmp_path / "shot.png"
    res = _run(tmp_path, f"--screenshot={shot}", "--window-size=1200,2000", (out / summary.html).as_uri())
    assert res.returncode == 0 and shot.is_file(), res.stderr[-2000:]
    assert _console_messages(res.stderr) == []
    img = mpimg.imread(shot)
    assert img.shape[0] >= 1000 and img.shape[1] >= 1000
    rgb = img[..., :3].astype(float)
    assert float(rgb.var()) > 0
    # not a single-colour page: a visible share of pixels differs from the background
    background = np.median(rgb.reshape(-1, 3), axis=0)
    assert float(np.mean(np.any(np.abs(rgb - background) > 0.1, axis=-1))) > 0.01
