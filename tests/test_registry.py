"""The registries: a controller and a fault defined here run through ``mbcdr run`` without
editing any file of the package, and every registry's names reach ``--help`` and the
cable file's validation."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from mbcdr_pin import cli
from mbcdr_pin.config.sections import parse_controller, parse_scenarios
from mbcdr_pin.config.validators import Reader
from mbcdr_pin.exceptions import ConfigError
from mbcdr_pin.registry import Key, Registry, Variant, markdown_table
from mbcdr_pin.variants import (
    CONTROLLERS,
    FAULTS,
    MONITORS,
    OBJECTIVES,
    SCENARIOS,
    ControllerContext,
    ControllerSpec,
    FaultSpec,
    FaultTargets,
    ScenarioSpec,
)

MODELS = Path(__file__).resolve().parent / "models"

# --------------------------------------------------------------------------------------
# A controller and a fault of this module (nothing in mbcdr_pin names them)
# --------------------------------------------------------------------------------------
#: The PD baseline with its stiffness scaled by a key of its own.
SCALE = Key("kp_scale", "float", default=1.0, range=(0.0, 100.0), lo_open=True,
            help="factor on the model's PD stiffness")


def build_scaled_pd(ctx: ControllerContext) -> Any:
    from mbcdr_pin.control.gains import PDGains
    from mbcdr_pin.control.pd import PDController

    class ScaledPD(PDController):
        name = "test-scaled-pd"

    scale = float(ctx.given.get("kp_scale", SCALE.default))
    gains = PDGains(scale * np.asarray(ctx.pd_gains.kp), ctx.pd_gains.kd)
    return ScaledPD(ctx.robot, ctx.reference, gains,
                    stretch_compensation=ctx.options.stretch_compensation,
                    tension_solver=ctx.tension_solver)


#: A load cell that reads ``size`` N less from its time on: the tension monitor must trip.
DROP = Key("size", "float", default=500.0, unit="N", range=(0.0, 1e4),
           help="how much less the cell reads")


def inject_drop(fault: Any, at: FaultTargets) -> None:
    at.load_cell.add_bias(fault.cable, -(DROP.default if fault.size is None else fault.size))


@pytest.fixture(scope="module")
def registered() -> Any:
    """The test's controller, fault and its scenario, registered for this module."""
    ctrl = CONTROLLERS.register(ControllerSpec(
        name="test-scaled-pd", help="the PD baseline, stiffness scaled", keys=(SCALE,),
        baseline="pd", build=build_scaled_pd))
    fault = FAULTS.register(FaultSpec(
        name="test-cell-drop", help="a load cell reads size N less", target="load_cell",
        size=DROP, monitors=("tension",), inject=inject_drop, strike="peak_tension"))
    scen = SCENARIOS.register(ScenarioSpec(
        name="test-cell-drop", help="a load cell drops", fault="test-cell-drop", cycles=1.0,
        checks={"converge": False, "transient_slack": True, "fault": True}))
    yield ctrl, fault, scen
    for reg, spec in ((CONTROLLERS, ctrl), (FAULTS, fault), (SCENARIOS, scen)):
        reg.unregister(spec.name)


def run_cli(argv: list[str]) -> tuple[int, str]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
        code = cli.main(argv)
    return code, out.getvalue()


@pytest.mark.slow
@pytest.mark.parametrize("cables", [None, MODELS / "arm2_6c.yaml"], ids=["leg", "arm2_6c"])
def test_outside_controller_and_fault_run(registered: Any, cables: Path | None,
                                          tmp_path: Path) -> None:
    from mbcdr_pin.sim.result import Result

    t_fault = 0.4
    argv = ["run", "--controller", "test-scaled-pd", "--scenario", "test-cell-drop",
            "--fault-time", str(t_fault), "--duration", "0.7", "--kp-scale", "2",
            "--no-figures", "--no-playback", "--quiet", "--out", str(tmp_path)]
    if cables is not None:
        argv += ["--cables", str(cables)]
    code, text = run_cli(argv)
    assert code in (0, 1), text                 # ran (a fault scenario may fail a check)
    res = Result.load(tmp_path / "result.h5")
    meta = res.meta
    assert meta["controller"]["name"] == "test-scaled-pd"
    assert meta["options"]["gains"]["kp_scale"] == 2.0
    (fault,) = meta["faults"]
    assert fault["kind"] == "test-cell-drop"
    dt = meta["options"]["dt_control"]
    assert t_fault <= fault["injected_s"] < t_fault + dt + 1e-12
    # the declared monitor tripped, on the cable the fault struck, right after the fault
    events = [e for e in meta["safety"]["events"] if e["kind"] not in ("state", "overrun")]
    assert events[0]["kind"] == "tension"
    assert events[0]["source"] == fault["cable"]
    state = np.asarray(res.safety_state)
    t = np.asarray(res.t)
    assert not np.any(state[t < t_fault - 1e-9])          # running until the fault
    k_trip = int(np.argmax(state > 0))
    assert state[k_trip] > 0 and t_fault <= t[k_trip] <= t_fault + 0.02
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["fault"]["kind"] == "test-cell-drop"
    assert summary["fault"]["size"] == DROP.default


def test_names_in_help_and_yaml(registered: Any) -> None:
    code, text = run_cli(["run", "--help"])
    assert code == 0
    flat = " ".join(text.split())
    for name in (*CONTROLLERS.names(), *SCENARIOS.names()):
        assert name in flat
    for fault in FAULTS:
        assert fault.name in flat            # its scenario
    for key in CONTROLLERS.all_keys():
        assert "--" + key.replace("_", "-") in flat
    assert "--kp-scale" in flat and "test-scaled-pd" in flat
    # the encoder glitch's default as declared (0.1 rad, the value the injection uses)
    assert "the jump of the reading (0.1 rad)" in flat
    # the cable file accepts the declared names and keys, and refuses others by name
    rd = Reader("cables.yaml")
    ok = parse_controller(rd, {"type": "test-scaled-pd", "kp_scale": 3.0}, 4)
    assert ok.type == "test-scaled-pd" and float(ok.gains["kp_scale"]) == 3.0
    with pytest.raises(ConfigError) as err:
        parse_controller(rd, {"type": "nope"}, 4)
    assert err.value.key == "controller.type"
    for name in CONTROLLERS.names():
        assert name in err.value.reason
    with pytest.raises(ConfigError) as err:
        parse_controller(rd, {"kp_scale": 0.0}, 4)        # its declared range: > 0
    assert err.value.key == "controller.kp_scale"
    with pytest.raises(ConfigError) as err:
        parse_controller(rd, {"objective": "max"}, 4)
    assert err.value.key == "controller.objective"
    assert all(name in err.value.reason for name in OBJECTIVES.names())
    cfg = parse_scenarios(rd, {"test-cell-drop": {"size": 80.0, "cable": "a"}}, ["j"], ["a"])
    assert cfg.faults["test-cell-drop"].size == 80.0
    with pytest.raises(ConfigError) as err:
        parse_scenarios(rd, {"no-such-fault": {"time": 1.0}}, ["j"], ["a"])
    assert err.value.key == "scenarios.no-such-fault"
    assert all(name in err.value.reason for name in FAULTS.names())
    with pytest.raises(ConfigError) as err:        # e-stop strikes no cable
        parse_scenarios(rd, {"e-stop": {"cable": "a"}}, ["j"], ["a"])
    assert err.value.key == "scenarios.e-stop.cable"


def test_unknown_name_lists_the_valid_ones() -> None:
    reg: Registry[Variant] = Registry("widget", "--widget")
    reg.register(Variant("b", "the second"))
    reg.register(Variant("a", "the first", keys=(Key("x", unit="m", default=0.5,
                                                       range=(0.0, 2.0)),)))
    assert reg.names() == ("b", "a")            # registration order
    assert "a" in reg and "c" not in reg
    with pytest.raises(ConfigError) as err:
        reg.get("c")
    assert err.value.key == "--widget" and "b, a" in err.value.reason
    with pytest.raises(ValueError):
        reg.register(Variant("a", "again"))
    table = markdown_table(reg).splitlines()
    assert table[0].startswith("| widget |")
    assert "| `a` | the first | `x` | float | 0.5 m | m | [0, 2] |" in table
    assert any(row.startswith("| `b` | the second |") for row in table)


def test_key_parse_bounds() -> None:
    rd = Reader(None)
    per_winch = Key("g", "floats", unit="1/s", range=(0.0, 10.0), lo_open=True)
    np.testing.assert_array_equal(per_winch.parse(rd, 2.0, "g", 3), [2.0, 2.0, 2.0])
    np.testing.assert_array_equal(per_winch.parse(rd, [1.0, 2.0, 3.0], "g", 3), [1, 2, 3])
    with pytest.raises(ConfigError) as err:
        per_winch.parse(rd, [1.0, 20.0, 3.0], "g", 3)
    assert err.value.key == "g[1]"
    with pytest.raises(ConfigError):
        per_winch.parse(rd, 0.0, "g", 3)
    assert Key("s", "str", choices=("a", "b")).parse(rd, "b", "s") == "b"


def test_every_fault_names_declared_monitors() -> None:
    monitors = set(MONITORS.names())
    for fault in FAULTS:
        assert fault.monitors and set(fault.monitors) <= monitors, fault.name
        assert fault.name in SCENARIOS              # every fault has its scenario
        assert SCENARIOS.get(fault.name).fault == fault.name


def test_one_default_objective() -> None:
    from mbcdr_pin.sim.options import RunOptions
    from mbcdr_pin.tension import TensionSolver

    assert OBJECTIVES.default == "mid_range"
    solver = TensionSolver(1, 2, 1.0, 9.0)
    assert solver.objective == RunOptions().objective == OBJECTIVES.default
    # min ½|T - c|² with W = [1, 1], U = 10, bounds [1, 9]: T = c + (10 - Σc)/2 (by hand)
    res = solver.solve(np.array([[1.0, 1.0]]), np.array([10.0]))
    np.testing.assert_allclose(res.T, [5.0, 5.0], atol=1e-9)
    res = TensionSolver(1, 2, [1.0, 3.0], [9.0, 9.0]).solve(np.array([[1.0, 1.0]]),
                                                             np.array([10.0]))
    np.testing.assert_allclose(res.T, [4.5, 5.5], atol=1e-9)      # c = (5, 6)
    res = TensionSolver(1, 2, [1.0, 3.0], [9.0, 9.0], objective="min_norm").solve(
        np.array([[1.0, 1.0]]), np.array([10.0]))
    np.testing.assert_allclose(res.T, [5.0, 5.0], atol=1e-9)      # c = 0


def test_entry_point_plugins_register_once(monkeypatch: pytest.MonkeyPatch,
                                           tmp_path: Path) -> None:
    import sys

    import mbcdr_pin.registry as registry

    # an installed distribution whose entry point names a module that registers a variant
    dist = tmp_path / "outside_pkg-1.0.dist-info"
    dist.mkdir()
    (dist / "entry_points.txt").write_text(
        "[console_scripts]\nx = y:z\n\n[mbcdr_pin.plugins]\nwidgets = outside_widgets\n")
    (tmp_path / "outside_widgets.py").write_text(
        "from mbcdr_pin.registry import Variant\n"
        "from test_registry_widgets import WIDGETS\n"
        "WIDGETS.register(Variant('from-a-plugin', 'registered by an outside package'))\n")
    holder = type(sys)("test_registry_widgets")
    reg: Registry[Variant] = Registry("widget", "--widget")
    holder.WIDGETS = reg  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "test_registry_widgets", holder)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(registry, "_plugins_loaded", False)
    assert registry.plugin_entry_points([str(tmp_path)]) == ["outside_widgets"]
    assert reg.names() == ("from-a-plugin",)
    assert reg.names() == ("from-a-plugin",)       # loaded once, not registered twice
    sys.modules.pop("outside_widgets", None)


@pytest.mark.slow
@pytest.mark.parametrize("kind", [f.name for f in FAULTS if not f.name.startswith("test-")])
def test_each_fault_trips_a_monitor_it_declares(kind: str, tmp_path: Path) -> None:
    """On the leg, the first trip of each built-in fault's scenario is one of the monitors
    its declaration names."""
    spec = FAULTS.get(kind)
    argv = ["run", "--scenario", kind, "--no-figures", "--no-playback", "--quiet",
            "--out", str(tmp_path)]
    if spec.timed:
        argv += ["--fault-time", "0.6", "--duration", "1.0"]
    code, text = run_cli(argv)
    assert code in (0, 1), text
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["trip_cause"] is not None, kind
    monitor = summary["trip_cause"].split(" ", 1)[0]
    assert monitor in spec.monitors, (kind, summary["trip_cause"])
    assert summary["fault"]["kind"] == kind


@pytest.mark.slow
def test_outside_monitor_joins_the_matrix(registered: Any, tmp_path: Path) -> None:
    """A monitor declared here, ordered first, trips on the test's load-cell drop before
    the built-in tension monitor, and names the cable."""
    from mbcdr_pin.variants import MonitorBlock, MonitorContext, MonitorSpec

    def rows(ctx: MonitorContext) -> list[MonitorBlock]:
        # a cell must read at least half its t_min: T - t_min / 2 >= 0
        t_min = np.asarray(ctx.robot.t_min, float)
        return [MonitorBlock({"T": np.ones(ctx.m)}, -0.5 * t_min,
                             tuple(ctx.robot.cable_names))]

    def detail(z: dict[str, Any], ch: int, settings: Any) -> str:
        return f"cell reads {z['T'][ch]:.1f} N"

    spec = MONITORS.register(MonitorSpec(
        name="test-half-t-min", help="a cell reads under half its t_min", rows=rows,
        detail=detail, names_cable=True, verdict="unusable", order=0.5))
    try:
        code, text = run_cli(["run", "--cables", str(MODELS / "arm2_6c.yaml"), "--scenario",
                              "test-cell-drop", "--fault-time", "0.3", "--duration", "0.5",
                              "--no-figures", "--no-playback", "--quiet",
                              "--out", str(tmp_path)])
    finally:
        MONITORS.unregister(spec.name)
    assert code in (0, 1), text
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["trip_cause"].startswith("test-half-t-min (")
    assert summary["detection_latency_s"] < 0.005
