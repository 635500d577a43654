"""Time and size of the static playback (and of the figures) for 10 s of motion.

Prints one JSON object: the seconds to write ``playback.html`` for 10 s sampled at 1 kHz
and played at 50 frames/s (the first run, which includes imports and loading the URDF,
and the median of 3 runs), its size in MB, and the seconds to write the figures. Target:
a few seconds and at most about 10 MB. The motion is the fabricated gait of
``tests/viz_fixtures.py``; pass a saved result file (``.h5`` or ``.npz``) to time that one instead::

    python benchmarks/bench_playback.py [out/result.h5]
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path
from statistics import median

import matplotlib

matplotlib.use("Agg")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from mbcdr_pin.sim.result import Result  # noqa: E402
from mbcdr_pin.viz.plots import write_figures  # noqa: E402
from mbcdr_pin.viz.static_html import animation_summary, write_playback_html  # noqa: E402

FPS = 50
DURATION = 10.0  # [s]


from _timing import dumps, take_markdown_option  # noqa: E402  (benchmarks/ is on sys.path)


def main(argv: list[str]) -> None:
    if argv:
        result = Result.load(argv[0])
        source = argv[0]
    else:
        from viz_fixtures import fabricate_result

        result = fabricate_result(duration=DURATION, dt=1e-3)
        source = "fabricated gait, default leg (tests/viz_fixtures.py)"
    with tempfile.TemporaryDirectory(prefix="mbcdr-bench-") as tmp:
        html = Path(tmp) / "playback.html"
        runs = []
        for _ in range(3):
            t0 = time.perf_counter()
            write_playback_html(result, html, fps=FPS)
            runs.append(time.perf_counter() - t0)
        text = html.read_text(encoding="utf-8")
        frames = max(n for tracks in animation_summary(text)["tracks"].values()
                     for n in tracks.values())
        t0 = time.perf_counter()
        figures = write_figures(result, Path(tmp) / "figures")
        fig_seconds = time.perf_counter() - t0
        out = {
            "source": source,
            "duration_s": round(result.duration, 3),
            "samples": result.n_samples,
            "fps": FPS,
            "frames": frames,
            "playback_write_seconds_first": round(runs[0], 3),  # with imports, URDF load
            "playback_write_seconds_median": round(median(runs), 3),
            "playback_html_MB": round(html.stat().st_size / 1e6, 3),
            "figures": len(figures),
            "figures_write_seconds": round(fig_seconds, 3),
            "target_seconds": "a few",
            "target_MB": 10.0,
        }
    print(dumps(out, indent=1))


if __name__ == "__main__":
    take_markdown_option()
    main(sys.argv[1:])
