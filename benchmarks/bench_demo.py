"""The figures' share of ``make demo`` (``mbcdr run`` on the defaults), side by side.

Runs the demo in fresh processes, as ``make demo`` does, in four modes, in alternation:

* ``before``: the figures as the first release wrote them: Matplotlib's constrained
  layout, ``savefig`` (two draws per figure), one figure after the other in the run's
  process, after its other outputs;
* ``after``: as they are written now, untouched: fixed margins
  (:mod:`mbcdr_pin.viz.fixed_layout`), one draw per figure, by workers forked before the
  simulation, which import Matplotlib while it runs and draw while the run writes its
  other outputs (:class:`mbcdr_pin.viz.figure_pool.WarmWorkers`);
* ``after_serial``: fixed margins and one draw per figure, one figure after the other in
  the run's process (what one CPU gets);
* ``no_figures``: ``--no-figures``.

The driver imports only what the run imports (no Matplotlib before the run asks for it).
Prints one JSON object: per mode, the median wall time of the whole process [s], the
time from the hand-over of the figures' work (after the simulation) to the end of the
run's wait for them [s] and the part of it the run spent waiting, and the figures' share
of the run, measured two ways: the figures' time over the run's wall time, and the
marginal cost, the run's wall time less that of ``--no-figures`` over the run's wall
time (the one that counts; target: at most 15 %).
Then ``in_process``: ``write_figures`` on the demo's own result, timed in this process
in the three ways, in alternation (median, fastest, CPU), and the share that the
fastest figures would take of the fastest run without figures; and ``cpu_estimate``,
the share on free CPUs from CPU times. The machine is shared:
the load average before and after is printed, and the modes alternate so that each sees
the same load.

    python benchmarks/bench_demo.py [ROUNDS]
"""

from __future__ import annotations

import contextlib
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from statistics import median

ROOT = Path(__file__).resolve().parents[1]

# The demo in this process, with the figures timed (and, for "before", the first
# release's way of writing: savefig, serial). The timings go to the file $BENCH_OUT:
# figures_s, from start_figures to the end of its wait (the workers draw while the run
# writes its other outputs, so this overlaps them), and waited_s, the time the run spent
# in that wait.
DRIVER = r"""
import contextlib, json, os, sys, time
mode = sys.argv[1]
from mbcdr_pin.viz import figure_pool           # imports no Matplotlib
spent, waited = [], []
Workers = figure_pool.WarmWorkers

def first_release():
    from mbcdr_pin.viz import gait_figures, plots
    plots.save_png = lambda fig, path, dpi: fig.savefig(path, dpi=dpi, format="png")
    plots.FixedMargins = gait_figures.FixedMargins = lambda: "constrained"
    plots.fixed_titles = contextlib.nullcontext

class Timed(Workers):
    def __init__(self, *a, **k):
        if mode in ("before", "after_serial"):
            k["workers"] = 1                   # no fork: wait() draws here, serially
        super().__init__(*a, **k)
    def submit(self, job):
        self._t0 = time.perf_counter()
        return super().submit(job)
    def wait(self):
        t1 = time.perf_counter()
        if mode == "before":
            first_release()
        try:
            return super().wait()
        finally:
            spent.append(time.perf_counter() - self._t0)
            waited.append(time.perf_counter() - t1)
figure_pool.WarmWorkers = Timed
from mbcdr_pin.cli import main
args = ["run", "--out", sys.argv[2], "--quiet"] + (["--no-figures"] if mode == "no_figures" else [])
try:
    code = main(args)
except SystemExit as exc:
    code = exc.code
with open(os.environ["BENCH_OUT"], "w") as fh:
    json.dump({"figures_s": sum(spent), "waited_s": sum(waited), "code": code}, fh)
"""

MODES = ("before", "after", "after_serial", "no_figures")
RUN_CPU: dict[str, list[float]] = {}     # CPU [s] of each run, by mode


def _children_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def _once(mode: str, tmp: Path) -> tuple[float, float, float]:
    out = tmp / f"out-{mode}"
    stats = tmp / f"stats-{mode}.json"
    env = dict(os.environ, BENCH_OUT=str(stats), MPLBACKEND="Agg")
    t0, cpu0 = time.perf_counter(), _children_cpu()
    subprocess.run([sys.executable, "-c", DRIVER, mode, str(out)], cwd=tmp, env=env,
                   check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    RUN_CPU.setdefault(mode, []).append(_children_cpu() - cpu0)
    info = json.loads(stats.read_text())
    if info["code"] not in (0, None):
        raise SystemExit(f"bench_demo: mbcdr run exited {info['code']} ({mode})")
    return wall, float(info["figures_s"]), float(info["waited_s"])


def _in_process(result_file: Path, out: Path, rounds: int) -> dict[str, dict[str, float]]:
    """write_figures on one result, three ways, in alternation: [s]."""
    import matplotlib

    matplotlib.use("Agg")
    from mbcdr_pin.sim.result import Result
    from mbcdr_pin.viz import gait_figures, plots

    result = Result.load(result_file)
    one_draw, fixed, titles = plots.save_png, plots.FixedMargins, plots.fixed_titles

    def savefig(fig, path, dpi):
        fig.savefig(path, dpi=dpi, format="png")

    def constrained():
        return "constrained"

    # (save, layout, titles, workers): the first release, then now
    ways = {"before": (savefig, constrained, contextlib.nullcontext, 1),
            "after_serial": (one_draw, fixed, titles, 1),
            "after": (one_draw, fixed, titles, None)}
    times: dict[str, list[float]] = {w: [] for w in ways}
    cpu: dict[str, list[float]] = {w: [] for w in ways}
    plots.write_figures(result, out, workers=1)          # warm (fonts, mathtext)
    for _ in range(rounds):
        for way, (save, layout, title_ctx, workers) in ways.items():
            plots.save_png = save
            plots.FixedMargins = gait_figures.FixedMargins = layout
            plots.fixed_titles = title_ctx
            t0, c0 = time.perf_counter(), time.process_time() + _children_cpu()
            plots.write_figures(result, out, workers=workers)
            times[way].append(time.perf_counter() - t0)
            cpu[way].append(time.process_time() + _children_cpu() - c0)
    plots.save_png = one_draw
    plots.FixedMargins = gait_figures.FixedMargins = fixed
    plots.fixed_titles = titles
    return {w: {"median_s": round(median(v), 3), "fastest_s": round(min(v), 3),
                "cpu_s": round(min(cpu[w]), 3)} for w, v in times.items()}


def main(argv: list[str]) -> None:
    rounds = int(argv[0]) if argv else 3
    load_before = os.getloadavg()
    walls: dict[str, list[float]] = {m: [] for m in MODES}
    figs: dict[str, list[float]] = {m: [] for m in MODES}
    waits: dict[str, list[float]] = {m: [] for m in MODES}
    with tempfile.TemporaryDirectory(prefix="mbcdr-bench-demo-") as tmp_name:
        tmp = Path(tmp_name)
        _once("after", tmp)                     # warm the caches (fonts, Numba, files)
        for _ in range(rounds):
            for mode in MODES:
                wall, fig, wait = _once(mode, tmp)
                walls[mode].append(wall)
                figs[mode].append(fig)
                waits[mode].append(wait)
        result_file = tmp / "out-after" / "result.h5"
        in_process = _in_process(result_file, tmp / "figures", max(3, 2 * rounds))
    base = median(walls["no_figures"])
    result: dict[str, object] = {"rounds": rounds, "cpus": os.cpu_count(),
                                 "load_average_before": [round(v, 2) for v in load_before]}
    for mode in ("before", "after", "after_serial"):
        wall, fig = median(walls[mode]), median(figs[mode])
        result[mode] = {"run_wall_s": round(wall, 3), "figures_s": round(fig, 3),
                        "run_waited_for_figures_s": round(median(waits[mode]), 3),
                        "figures_share_inside": round(fig / wall, 3),
                        "figures_share_marginal": round((wall - base) / wall, 3)}
    result["no_figures_run_wall_s"] = round(base, 3)
    result["figures_speedup"] = round(median(figs["before"]) / median(figs["after"]), 2)
    fastest_base = min(walls["no_figures"])
    for mode in ("before", "after_serial", "after"):
        f = in_process[mode]
        f["share_of_fastest_run"] = round(f["fastest_s"] / (fastest_base + f["fastest_s"]), 3)
    result["in_process"] = in_process
    # From CPU times, which a loaded machine disturbs less than wall times: the share on
    # free CPUs, the run without figures taking its CPU time as wall time and the
    # figures their CPU time over the processes that draw them (at most the CPUs).
    base_cpu = min(RUN_CPU["no_figures"])
    procs = min(os.cpu_count() or 1, 8)
    free = {}
    for mode, spread in (("before", 1), ("after_serial", 1), ("after", procs)):
        fig = in_process[mode]["cpu_s"] / spread
        free[mode] = round(fig / (base_cpu + fig), 3)
    result["cpu_estimate"] = {"run_without_figures_cpu_s": round(base_cpu, 3),
                              "figures_share_on_free_cpus": free}
    result["target_share"] = 0.15
    result["load_average_after"] = [round(v, 2) for v in os.getloadavg()]
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main(sys.argv[1:])
