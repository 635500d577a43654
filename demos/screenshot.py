"""Screenshot a playback with headless Chromium (the README's ``docs/playback.png``).

Usage::

    python demos/screenshot.py out/result.h5 docs/playback.png --tensions docs/fig_tensions.png
    python demos/screenshot.py --fabricated docs/playback.png --tensions docs/fig_tensions.png
    python demos/screenshot.py out/playback.html docs/playback.png     # an existing page

It writes the playback HTML (for a result file, ``.h5`` or ``.npz``), opens it from
``file://`` in Debian's headless Chromium through selenium and the system chromedriver
(``/usr/bin/chromium``, ``/usr/bin/chromedriver``: ``apt-get install chromium
chromium-driver``; nothing is downloaded), waits for the animation to reach ``--at``
seconds, and saves the window.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu",
                  "--disable-background-networking", "--disable-component-update",
                  "--disable-sync", "--no-first-run")


def chromium(user_data_dir: Path, size: tuple[int, int] = (1000, 800)):
    """A headless Chromium driven by the system chromedriver (no download)."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={user_data_dir}")
    options.add_argument(f"--window-size={size[0]},{size[1]}")
    driver = webdriver.Chrome(service=Service(executable_path=CHROMEDRIVER), options=options)
    # The window size includes the browser's frame: fix the page's viewport instead.
    driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", {
        "width": size[0], "height": size[1], "deviceScaleFactor": 1, "mobile": False})
    driver.set_page_load_timeout(30)
    driver.set_script_timeout(10)
    return driver


def wait_for_time(driver, at: float, timeout: float = 30.0) -> float:
    """Wait until the page's animation clock passes ``at`` [s]; returns that time."""
    deadline = time.monotonic() + timeout
    now = -1.0
    while time.monotonic() < deadline:
        now = float(driver.execute_script(
            "return (window.viewer && viewer.animator) ? viewer.animator.time : -1;"))
        if now >= at:
            return now
        time.sleep(0.05)
    raise TimeoutError(f"the animation did not reach t = {at} s within {timeout} s "
                       f"(last t = {now})")


def capture(html: Path, png: Path, *, at: float = 2.3, size: tuple[int, int] = (1000, 800),
            pause: bool = True) -> Path:
    """Open ``html`` headless, let it play to ``at`` seconds, and save a screenshot."""
    with tempfile.TemporaryDirectory(prefix="mbcdr-chromium-") as profile:
        driver = chromium(Path(profile), size)
        try:
            driver.get(Path(html).resolve().as_uri())
            wait_for_time(driver, at)
            if pause:  # a sharp, reproducible frame
                driver.execute_script(
                    "var a = viewer.animator; a.pause(); a.seek(arguments[0]);"
                    "a.display_progress(arguments[0]); viewer.render();", at)
                time.sleep(0.3)
            png.parent.mkdir(parents=True, exist_ok=True)
            driver.save_screenshot(str(png))
        finally:
            driver.quit()
    return png


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("source", nargs="?", help="a result file (.h5 or .npz) or a playback .html")
    p.add_argument("png", help="the screenshot to write, e.g. docs/playback.png")
    p.add_argument("--fabricated", action="store_true",
                   help="use a made-up gait of the default leg instead of a saved run")
    p.add_argument("--at", type=float, default=2.3, help="animation time to show [s]")
    p.add_argument("--html", help="also keep the playback HTML here")
    p.add_argument("--tensions", help="also write the tension figure (fig. 4) here, "
                   "e.g. docs/fig_tensions.png")
    args = p.parse_args(argv)
    if not (Path(CHROMEDRIVER).is_file() and Path(CHROMIUM).is_file()):
        print("needs Debian's chromium and chromium-driver: "
              "apt-get install chromium chromium-driver", file=sys.stderr)
        return 2
    from mbcdr_pin.sim.result import Result
    from mbcdr_pin.viz.static_html import write_playback_html

    result = None
    if args.fabricated:
        sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
        from viz_fixtures import fabricate_result

        result = fabricate_result(duration=3.2)
    elif args.source and not args.source.endswith(".html"):
        result = Result.load(args.source)
    elif not args.source:
        p.error("give a result file (.h5, .npz), a playback .html, or --fabricated")
    with tempfile.TemporaryDirectory(prefix="mbcdr-shot-") as tmp:
        if result is None:
            html = Path(args.source)
        else:
            html = Path(args.html) if args.html else Path(tmp) / "playback.html"
            write_playback_html(result, html)
        capture(html, Path(args.png), at=args.at)
    print(args.png)
    if args.tensions:
        if result is None:
            p.error("--tensions needs a result file or --fabricated")
        import matplotlib

        matplotlib.use("Agg")
        from mbcdr_pin.viz.plots import DPI, fig_tensions

        Path(args.tensions).parent.mkdir(parents=True, exist_ok=True)
        fig_tensions(result).savefig(args.tensions, dpi=DPI)
        print(args.tensions)
    return 0


if __name__ == "__main__":
    sys.exit(main())
