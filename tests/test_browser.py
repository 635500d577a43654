"""The static playback in a real browser: Debian's headless Chromium through selenium.

Uses only the system browser and driver (``/usr/bin/chromium``, ``/usr/bin/chromedriver``;
``apt-get install chromium chromium-driver``), never a downloaded one. Without them the
test is skipped, unless ``CI=true``: then it fails, because CI must run it.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
import pytest
from viz_fixtures import fabricate_result

CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run")
SKIN = np.array([0.93, 0.72, 0.55])  # the URDF's "skin" material
PAGE_TIMEOUT = 60.0  # [s] every wait is bounded (a guard: it fails the test, never passes it)


def _require(condition: bool, reason: str) -> None:
    if condition:
        return
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"CI=true but {reason}")
    pytest.skip(reason)


@pytest.fixture()
def driver(tmp_path):
    _require(CHROMIUM.is_file() and CHROMEDRIVER.is_file(),
             "needs Debian's /usr/bin/chromium and /usr/bin/chromedriver "
             "(apt-get install chromium chromium-driver)")
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        _require(False, "needs selenium (pip install selenium)")
    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for flag in FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={tmp_path / 'chromium-profile'}")
    options.add_argument("--window-size=1000,800")
    drv = webdriver.Chrome(service=Service(executable_path=str(CHROMEDRIVER)), options=options)
    try:
        drv.set_page_load_timeout(PAGE_TIMEOUT)
        drv.set_script_timeout(10)
        yield drv
    finally:
        drv.quit()


def _screenshot(drv) -> np.ndarray:
    import matplotlib.image as mpimg

    return mpimg.imread(io.BytesIO(drv.get_screenshot_as_png()), format="png")[..., :3]


def _skin_mask(img: np.ndarray) -> np.ndarray:
    """Pixels of the skin's hue under any lighting: the same chromaticity (rgb / sum) as
    the material within 0.02, and a brightness between 0.6 and 1.15 of the material's."""
    total = img.sum(axis=-1)
    chroma = img / np.maximum(total, 1e-6)[..., None]
    target = SKIN / SKIN.sum()
    close = np.all(np.abs(chroma - target) < 0.02, axis=-1)
    return close & (total > 0.6 * SKIN.sum()) & (total < 1.15 * SKIN.sum())


def _cable_mask(img: np.ndarray) -> np.ndarray:
    """Blue-ish or red-ish pixels (the tension colours; nothing else in the scene is)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    blue = (b > 0.5) & (b - r > 0.3) & (b - g > 0.25)
    red = (r > 0.5) & (r - g > 0.35) & (r - b > 0.2)
    return blue | red


@pytest.mark.slow
def test_playback_plays_in_headless_chromium(driver, leg, tmp_path):
    from selenium.webdriver.support.ui import WebDriverWait

    from mbcdr_pin.viz.static_html import write_playback_html

    html = write_playback_html(fabricate_result(leg, duration=2.5), tmp_path / "playback.html",
                               robot=leg)
    driver.get(html.resolve().as_uri())
    wait = WebDriverWait(driver, PAGE_TIMEOUT, poll_frequency=0.1)
    wait.until(lambda d: d.execute_script(
        "return typeof mbcdrCommands !== 'undefined' && mbcdrCommands.length > 0 &&"
        " document.body.getAttribute('data-mbcdr-commands') == mbcdrCommands.length;"),
        message="the page did not run its recorded meshcat commands")
    wait.until(lambda d: d.execute_script(
        "return !!(viewer.animator && viewer.animator.playing"
        " && viewer.animator.time > 0.3);"),
        message="the animation did not start playing by itself")
    wait.until(lambda d: float(d.find_element("id", "mbcdr-time").text) > 0.0,
               message="the legend's clock does not run")
    # the legend overlay is drawn in the tension colours too: keep it out of the pixels
    driver.execute_script("var e = document.getElementById('mbcdr-legend');"
                          "if (e) { e.style.display = 'none'; }"
                          "viewer.animator.pause();")

    def frame_at(t: float) -> np.ndarray:
        """The screen once the page has drawn its animation at time t [s]."""
        driver.execute_script("viewer.animator.seek(arguments[0]);", t)
        wait.until(lambda d: d.execute_script(
            "var t = arguments[0];"
            "return !viewer.needs_render && viewer.animator.actions.length > 0 &&"
            " viewer.animator.actions.every(function (a) {"
            "   return Math.abs(a.time - t) < 1e-6; });", t),
            message=f"the page did not draw its animation at t = {t} s")
        driver.execute_async_script(  # two frames: the drawn canvas is on the screen
            "var done = arguments[arguments.length - 1];"
            "requestAnimationFrame(function () { requestAnimationFrame(done); });")
        return _screenshot(driver)

    first = frame_at(0.2)
    second = frame_at(1.2)

    h, w, _ = first.shape
    assert h > 300 and w > 500
    # the background is a vertical gradient: compare each pixel with its row's median
    row_background = np.median(first, axis=1, keepdims=True)
    drawn = np.any(np.abs(first - row_background) > 0.08, axis=-1)
    assert drawn.mean() > 0.05, f"the canvas is {1 - drawn.mean():.1%} background"
    skin = _skin_mask(first)
    assert skin.sum() > 0.01 * h * w, f"leg: only {skin.sum()} skin-coloured pixels"
    cables = _cable_mask(first)
    assert cables.sum() > 200, f"cables: only {cables.sum()} blue/red pixels"
    # the animation moves: its frames 1 s apart differ
    moved = np.any(np.abs(first - second) > 0.1, axis=-1)
    assert moved.mean() > 0.005, f"only {moved.mean():.4%} of the pixels changed in 1 s"
    print(f"drawn: {drawn.mean():.3f}, skin: {skin.sum()}, "
          f"cables: {cables.sum()}, moved: {moved.mean():.4f}")
    # the leg and the cables moved (not only, say, a clock)
    scene = skin | cables | _skin_mask(second) | _cable_mask(second)
    assert (moved & scene).sum() > 500, f"only {(moved & scene).sum()} leg/cable pixels moved"
    errors = [e for e in driver.get_log("browser") if e.get("level") == "SEVERE"] \
        if hasattr(driver, "get_log") else []
    assert not errors, errors
