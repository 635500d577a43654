"""The result file (``result.h5``): streamed runs, block-wise summaries, CSV export.

* A run streamed to its file in small chunks gives, array for array, exactly the run
  held in memory (leg and a non-leg model), and the recorder never holds more than one
  chunk of rows.
* The summary does not depend on the blocks it is computed in, and its numbers agree
  with a direct whole-array computation written here (numpy on the full arrays:
  ``numpy.gradient`` for the accelerations, masks for the windows).
* ``to_csv(every=N)`` keeps samples 0, N, 2N, ... across chunk boundaries.
* A failed or bad file never passes for a result.
"""

from __future__ import annotations

import math
import re

import h5py
import numpy as np
import pytest
from problems import generic_robot, leg_robot

from mbcdr_pin.exceptions import ResultError
from mbcdr_pin.report.metrics import summarize
from mbcdr_pin.report.outputs import OutputDir
from mbcdr_pin.sim.options import merge_options
from mbcdr_pin.sim.recorder import Recorder, RecordLayout
from mbcdr_pin.sim.result import Result
from mbcdr_pin.sim.result_file import FileSink
from mbcdr_pin.sim.scenarios import run_scenario

CHUNK = 37          # rows per chunk: small and prime, so that blocks straddle everything


@pytest.fixture(scope="module")
def leg():
    return leg_robot()


@pytest.fixture(scope="module")
def arm():
    return generic_robot("planar_2r")


def runs(robot, scenario, tmp, **cli):
    """The scenario held in memory and streamed to ``tmp/<label>.h5`` in CHUNK rows."""
    opts = merge_options(robot, scenario, {"progress": False, **cli})
    mem = run_scenario(robot, opts)
    disk = run_scenario(robot, opts, record_to=lambda label: tmp / f"{label}.h5",
                        chunk_rows=CHUNK)
    return [(a.result, b.result) for a, b in zip(mem, disk, strict=True)]


def same_numbers(a, b, path=""):
    """Summaries equal: exactly for counts and flags, to 1e-12 for sums of floats."""
    if isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            same_numbers(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            same_numbers(x, y, f"{path}[{i}]")
    elif isinstance(a, float) and isinstance(b, float):
        assert b == pytest.approx(a, rel=1e-12, abs=1e-15), path
    else:
        assert a == b, path


TIMING = {"controller_tick_us_median", "realtime_factor", "supervisor_us_median",
          "loop_us_per_plant_step", "loop_us_per_plant_step_median",
          "split_controller_us_median", "split_supervisor_us_median", "split_plant_us_median",
          "split_sensors_us_median", "split_recorder_us_median"}  # clocks


@pytest.mark.slow
@pytest.mark.parametrize("model,scenario,cli", [
    ("leg", "nominal", {"duration": 0.6}),
    ("leg", "cable-break", {}),
    ("arm", "disturbance", {}),
])
def test_streamed_run_equals_the_run_in_memory(model, scenario, cli, request, tmp_path):
    robot = request.getfixturevalue(model)
    for mem, disk in runs(robot, scenario, tmp_path, **cli):
        assert disk.path is not None and disk.path.is_file()
        assert mem.n_samples > 5 * CHUNK          # several chunks were flushed
        assert set(disk.arrays) == set(mem.arrays)
        for k in mem.arrays:
            np.testing.assert_array_equal(disk.arrays[k], mem.arrays[k], err_msg=k)
        back = Result.load(disk.path)             # what view and the figures read
        np.testing.assert_array_equal(back.attach, mem.attach)
        assert back.meta["joint_names"] == list(robot.joint_names)
        with h5py.File(disk.path) as f:           # chunked as asked, labelled for others
            assert f["theta"].chunks[0] == CHUNK
            assert list(f["T"].attrs["labels"]) == list(robot.cable_names)
            assert f["T"].attrs["unit"] == "N"
        s_mem, s_disk = summarize(mem), summarize(back)
        for k in TIMING:
            s_mem.pop(k), s_disk.pop(k)
        same_numbers(s_mem, s_disk)


def test_the_recorder_holds_one_chunk_whatever_the_run():
    n, m, K, chunk = 2, 3, 1000, 64
    sink_rows, firsts = [], []

    class Counting:
        def append(self, block):
            sink_rows.append(block["t"].shape[0])
            firsts.append(block["theta"][0, 0])

    rec = Recorder(RecordLayout(K, n, m), sink=Counting(), chunk_rows=chunk)
    assert rec.rows.shape[0] == chunk
    z = np.zeros(2 * (n + m))

    class Ctl:
        T_d = s = e = q_d = dq_d = np.zeros(m)

    for k in range(K):
        rec.record(k, z + k, np.zeros(m), np.zeros(m),
                   (np.zeros(m), np.zeros((m, 3)), None), Ctl, np.zeros(m), np.zeros(m))
        if rec.full(k):
            rec.flush(k + 1)
    rec.flush(K)
    assert rec.peak_rows == chunk and rec.rows.shape[0] == chunk
    assert sum(sink_rows) == K and max(sink_rows) == chunk
    assert firsts == [float(k) for k in range(0, K, chunk)]   # tick k's row holds k


@pytest.mark.slow
@pytest.mark.parametrize("model,scenario,cli", [
    ("leg", "nominal", {"duration": 5.5}),       # a steady window of one period
    ("leg", "convergence", {}),                  # a transient window and convergence
    ("leg", "cable-break", {}),                  # the safety figures
    ("arm", "disturbance", {}),                  # a pulse, and the recovery
])
def test_summary_independent_of_blocks_and_equal_to_whole_arrays(model, scenario, cli,
                                                                 request):
    robot = request.getfixturevalue(model)
    opts = merge_options(robot, scenario, {"progress": False, **cli})
    for run in run_scenario(robot, opts):
        r = run.result
        whole = summarize(r)
        for rows in (1, 3, 53, 1000):
            same_numbers(whole, summarize(r, block_rows=rows))
        a, meta = r.arrays, r.meta
        t, T, tau = a["t"], a["T"], a["tau"]
        # the direct computation on the whole arrays
        assert whole["tension_min_n"] == T.min() and whole["tension_max_n"] == T.max()
        slack = np.any(T < meta["slack_tension_n"], axis=1)
        assert whole["slack_events"] == np.count_nonzero(slack)
        assert whole["chattering_nm_per_s"] == pytest.approx(
            np.abs(np.diff(tau, axis=0)).sum() / (t[-1] - t[0]), rel=1e-12)
        eq = np.max(np.abs(a["q"] - a["q_task"]), axis=1)
        above = np.flatnonzero(~(eq < meta["convergence_tol_rad"]))
        if above.size == 0:
            assert whole["convergence_time_s"] == 0.0
        elif above[-1] == t.size - 1:
            assert whole["convergence_time_s"] is None
        else:
            assert whole["convergence_time_s"] == pytest.approx(t[above[-1] + 1] - t[0])
        w0, w1 = whole["steady_window_s"]
        inside = (t >= w0 - 1e-12) & (t <= w1 + 1e-12)
        err = a["theta"][inside] - a["theta_d"][inside]
        assert whole["steady_rms_error_theta_rad"] == pytest.approx(
            math.sqrt(np.mean(err ** 2)), rel=1e-10)
        if whole["transient_window_s"] is not None:
            u0, u1 = whole["transient_window_s"]
            win = (t >= u0 - 1e-12) & (t <= u1 + 1e-12)
            acc = np.gradient(a["dtheta"], t, axis=0)
            jerk = np.gradient(acc, t, axis=0)
            np.testing.assert_allclose(whole["peak_accel_rad_s2"],
                                       np.abs(acc[win]).max(axis=0), rtol=1e-9)
            np.testing.assert_allclose(whole["peak_jerk_rad_s3"],
                                       np.abs(jerk[win]).max(axis=0), rtol=1e-9)
        if whole.get("stop_time_s") is not None:
            t0 = whole["fault_time_s"]
            after = t >= t0 - 1e-9
            moving = np.flatnonzero(np.max(np.abs(a["dtheta"][after]), axis=1)
                                    >= meta["safety"]["settings"]["rest_speed"])
            k = np.flatnonzero(after)[0] + (moving[-1] + 1 if moving.size else 0)
            assert whole["stop_time_s"] == pytest.approx(t[k] - t0 if moving.size else 0.0)


@pytest.mark.slow
def test_csv_every_n_keeps_samples_across_chunks(arm, tmp_path):
    ((mem, disk),) = runs(arm, "nominal", tmp_path, duration=0.5)
    for every in (1, 7, 40):                      # below, between and above the chunk
        path = disk.to_csv(tmp_path / f"every{every}.csv", every=every)
        header, *rows = path.read_text().splitlines()
        table = np.array([[float(v) for v in row.split(",")] for row in rows])
        assert table.shape[0] == math.ceil(mem.n_samples / every)
        cols = header.split(",")
        np.testing.assert_allclose(table[:, cols.index("t[s]")], mem.t[::every], atol=1e-9)
        j = cols.index(f"T_{arm.cable_names[1]}[N]")
        np.testing.assert_allclose(table[:, j], mem.T[::every, 1], rtol=1e-8)
    with pytest.raises(ResultError, match="every"):
        disk.to_csv(tmp_path / "bad.csv", every=0)


def test_a_failed_run_leaves_no_result_file(arm, tmp_path):
    sink = FileSink(tmp_path / "result.h5", chunk_rows=8)
    sink.append({"t": np.zeros(8), "theta": np.zeros((8, 2))})
    sink.discard()
    assert list(tmp_path.iterdir()) == []
    # an interrupted run's temporary file is cleared by the next run in the folder
    out = tmp_path / "out"
    out.mkdir()
    (out / ".result.h5.abc123.h5").write_bytes(b"partial")
    prepared = OutputDir(out).prepare()
    # what is left is the new run's own lock on the folder, until it releases it
    assert [p.name for p in out.iterdir()] == [".lock"]
    prepared.release()
    assert not any(out.iterdir())


def test_bad_result_files_are_refused(tmp_path):
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["t"] = np.zeros(3)
    with pytest.raises(ResultError, match="not an mbcdr result file"):
        Result.load(other)
    unfinished = tmp_path / "unfinished.h5"
    with h5py.File(unfinished, "w") as f:
        f.attrs["format"] = "mbcdr-pin result"
        f["t"] = np.zeros(3)
        f["theta"] = np.zeros((3, 2))
    with pytest.raises(ResultError, match="no metadata"):
        Result.load(unfinished)
    text = tmp_path / "text.h5"
    text.write_text("hello\n")
    with pytest.raises(ResultError):
        Result.load(text)


@pytest.mark.slow
def test_npz_of_earlier_releases_still_loads(arm, tmp_path):
    ((mem, _),) = runs(arm, "nominal", tmp_path, duration=0.2)
    back = Result.load(mem.save(tmp_path / "old.npz"))
    assert back.path is None
    np.testing.assert_array_equal(back.theta, mem.theta)
    h5 = Result.load(mem.save(tmp_path / "new.h5"))
    np.testing.assert_array_equal(h5.theta, mem.theta)


@pytest.mark.slow
@pytest.mark.parametrize("model", ["leg", "arm2_6c"])
def test_the_playback_of_a_therapy_length_run_stays_within_12_mb(model, tmp_path):
    """30 minutes of a real run's motion (a 2 s run sampled every 20 ms, played over and
    over) saved as a result file: the page is decimated, says so, and stays small."""
    from mbcdr_pin.viz.static_html import animation_summary, write_playback_html

    robot = leg_robot() if model == "leg" else generic_robot(model)
    (run,) = run_scenario(robot, merge_options(robot, "nominal",
                                               {"duration": 2.0, "progress": False}))
    short, reps, dt = run.result, 900, 0.02
    keep = np.arange(0, short.n_samples - 1, 20)
    arrays = {k: np.concatenate([np.asarray(v)[keep]] * reps)
              for k, v in short.arrays.items() if k != "t"}
    arrays["t"] = np.linspace(0.0, 1800.0, keep.size * reps)
    long = Result(arrays=arrays, meta=dict(short.meta))
    assert long.duration == 1800.0 and long.arrays["t"][1] == pytest.approx(dt, rel=1e-3)
    saved = Result.load(long.save(tmp_path / "result.h5"))
    with pytest.warns(UserWarning, match="frames/s"):
        page = write_playback_html(saved, tmp_path / "playback.html", robot=robot)
    html = page.read_text()
    assert page.stat().st_size <= 12 * 2**20
    # the legend states the decimation: frames, rate, and which ticks
    note = re.search(r"(\d+) frames at ([\d.]+) frames/s: every (\d+)(st|nd|rd|th) tick "
                     r"of 1800 s", html)
    assert note, "the legend does not say how the playback was decimated"
    n_frames, fps, every = int(note[1]), float(note[2]), int(note[3])
    assert 1000 <= n_frames <= 8000
    assert fps == pytest.approx((n_frames - 1) / 1800.0, rel=1e-2)
    assert every == round((long.n_samples - 1) / (n_frames - 1))
    frames = animation_summary(html)
    assert frames["fps"] == pytest.approx(fps, rel=1e-2)
    assert max(n for tr in frames["tracks"].values() for n in tr.values()) <= n_frames
