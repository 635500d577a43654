"""Every bad value in cables.yaml raises ConfigError naming the file, the key and the value."""

from __future__ import annotations

import copy
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import ROOT

from mbcdr_pin import CableRobot, ConfigError
from mbcdr_pin.config import load_config, load_yaml
from mbcdr_pin.config.resources import default_cables, default_urdf, example_robot_data_path


@pytest.fixture(scope="module")
def raw() -> dict:
    # a JSON round trip un-shares the YAML aliases (&winch, *winch) between cables
    return json.loads(json.dumps(load_yaml(default_cables())))


def write(tmp_path: Path, data: dict) -> Path:
    data = copy.deepcopy(data)
    data.setdefault("robot", str(default_urdf()))
    if not Path(str(data["robot"])).is_absolute():
        data["robot"] = str(ROOT / data["robot"])
    path = tmp_path / "cables.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def expect_error(tmp_path: Path, data: dict, key: str, value_text: str | None = None) -> str:
    path = write(tmp_path, data)
    with pytest.raises(ConfigError) as info:
        CableRobot.from_files(None, path)
    msg = str(info.value)
    assert str(path) in msg
    assert key in msg, msg
    if value_text is not None:
        assert value_text in msg, msg
    assert "\n" not in msg
    return msg


def mutate(raw: dict, fn) -> dict:
    d = copy.deepcopy(raw)
    fn(d)
    return d


def test_default_config_loads(raw):
    cfg = load_config(default_cables())
    assert cfg.joints == ("hip", "knee", "ankle")
    assert cfg.n_cables == 4
    assert all(c.t_min > 0 for c in cfg.cables)


CASES = [
    ("unknown link", lambda d: d["cables"][1]["attachment"].__setitem__("link", "femur"),
     "cables[1].attachment.link", "femur"),
    ("unknown joint", lambda d: (d.__setitem__("joints", ["hip", "knee", "ankel"]),
                                 d["roles"].__setitem__("ankle", "ankel")),
     "joints[2]", "ankel"),
    ("vector length", lambda d: d["cables"][0].__setitem__("anchor", [0.1, 0.2]),
     "cables[0].anchor", "[0.1, 0.2]"),
    ("point length", lambda d: d["cables"][2]["attachment"].__setitem__("point", [0.1]),
     "cables[2].attachment.point", None),
    ("non-numeric", lambda d: d["cables"][3]["winch"].__setitem__("inertia", "heavy"),
     "cables[3].winch.inertia", "heavy"),
    ("nan", lambda d: d["cables"][0]["cable"].__setitem__("stiffness", float("nan")),
     "cables[0].cable.stiffness", "nan"),
    ("t_min <= 0", lambda d: d["cables"][2]["bounds"].__setitem__("t_min", -70.0),
     "cables[2].bounds.t_min", "-70"),
    ("t_min = 0", lambda d: d["cables"][2]["bounds"].__setitem__("t_min", 0.0),
     "cables[2].bounds.t_min", "0.0"),
    ("t_min >= t_max", lambda d: d["cables"][1]["bounds"].update(t_min=50.0, t_max=40.0),
     "cables[1].bounds.t_max", "40"),
    ("negative stiffness", lambda d: d["cables"][0]["cable"].__setitem__("stiffness", -1.0),
     "cables[0].cable.stiffness", "-1"),
    ("negative inertia", lambda d: d["cables"][0]["winch"].__setitem__("inertia", -1e-4),
     "cables[0].winch.inertia", None),
    ("negative friction", lambda d: d["cables"][3]["winch"].__setitem__("coulomb", -0.1),
     "cables[3].winch.coulomb", "-0.1"),
    ("negative viscous", lambda d: d["cables"][3]["winch"].__setitem__("viscous", -0.1),
     "cables[3].winch.viscous", "-0.1"),
    ("duplicate name", lambda d: d["cables"][2].__setitem__("name", d["cables"][0]["name"]),
     "cables[2].name", None),
    ("missing key", lambda d: d["cables"][1]["winch"].pop("pitch"),
     "cables[1].winch.pitch", None),
    ("missing top key", lambda d: d.pop("joints"), "joints", None),
    ("unknown key", lambda d: d["cables"][0]["bounds"].__setitem__("t_mx", 3.0),
     "cables[0].bounds.t_mx", None),
    ("unknown top key", lambda d: d.__setitem__("gravty", [0, 0, -9.81]), "gravty", None),
    ("torque limit", lambda d: d["cables"][0]["bounds"].__setitem__("t_max", 5000.0),
     "cables[0].bounds.t_max", "5000"),
    ("joint order", lambda d: d.__setitem__("joints", ["knee", "hip", "ankle"]),
     "joints", None),
    ("gravity length", lambda d: d.__setitem__("gravity", [0.0, -9.81]), "gravity", None),
    ("unknown anchor frame",
     lambda d: d["cables"][0].__setitem__("anchor", {"relative_to": "hipp", "point": [0, 0, 0]}),
     "cables[0].anchor.relative_to", "hipp"),
    ("along out of range",
     lambda d: d["cables"][0].__setitem__("attachment", {"link": "thigh", "along": 1.5}),
     "cables[0].attachment.along", "1.5"),
]


@pytest.mark.parametrize("what,fn,key,value", CASES, ids=[c[0] for c in CASES])
def test_bad_values_raise(tmp_path, raw, what, fn, key, value):
    expect_error(tmp_path, mutate(raw, fn), key, value)


def test_urdf_that_does_not_parse(tmp_path, raw, capfd):
    # the error names the URDF itself (not the cable file's robot: key), in one line that
    # folds urdfdom's own message in; urdfdom prints nothing of its own
    bad = tmp_path / "broken.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    path = write(tmp_path, mutate(raw, lambda d: d.__setitem__("robot", str(bad))))
    with pytest.raises(ConfigError) as info:
        CableRobot.from_files(None, path)
    msg = str(info.value)
    assert msg.startswith(str(bad)) and "\n" not in msg
    assert "urdfdom" in msg and "XML" in msg
    assert capfd.readouterr().err == ""


def test_missing_files(tmp_path):
    with pytest.raises(ConfigError, match="file not found"):
        load_config(tmp_path / "nope.yaml")
    with pytest.raises(ConfigError, match="is a folder, not a file"):
        load_config(tmp_path)
    with pytest.raises(ConfigError, match="URDF file not found"):
        CableRobot.from_files(tmp_path / "nope.urdf", default_cables())


def test_yaml_syntax_error(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("robot: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(p)


def test_yaml_12_floats(tmp_path):
    # PyYAML alone reads 5.0e4 and 1.0e-3 as strings (YAML 1.1); our loader reads numbers.
    p = tmp_path / "floats.yaml"
    p.write_text("a: 5.0e4\nb: 1.0e-3\nc: 5e4\nd: -2.5E+2\ne: version\n")
    assert yaml.safe_load(p.read_text())["a"] == "5.0e4"
    data = load_yaml(p)
    assert data == {"a": 5.0e4, "b": 1.0e-3, "c": 5e4, "d": -250.0, "e": "version"}


def test_along_attachment_equals_absolute_point(tmp_path, raw):
    leg = CableRobot.from_files(None, default_cables())
    knee = leg.frame_position("knee", np.zeros(3))
    hip = leg.frame_position("hip", np.zeros(3))
    d = mutate(raw, lambda d: d["cables"][0].__setitem__(
        "attachment", {"link": "thigh", "along": 0.5, "offset": [0.05, 0.0, 0.0]}))
    r2 = CableRobot.from_files(None, write(tmp_path, d))
    np.testing.assert_allclose(r2.attachment_points(np.zeros(3))[0],
                               0.5 * (hip + knee) + [0.05, 0.0, 0.0], atol=1e-12)


def test_every_shipped_urdf_loads_and_steps():
    import pinocchio as pin
    import yourdfpy

    urdfs = sorted((ROOT / "urdf").glob("*.urdf"))
    urdfs.append(example_robot_data_path(
        "double_pendulum_description/urdf/double_pendulum_simple.urdf"))
    assert len(urdfs) >= 3
    for path in urdfs:
        model = pin.buildModelFromUrdf(str(path))
        data = model.createData()
        q = pin.neutral(model)
        v = np.zeros(model.nv)
        a = pin.aba(model, data, q, v, np.zeros(model.nv))
        assert np.all(np.isfinite(a)), path
        robot = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False)
        assert len(robot.robot.joints) >= 1, path


@pytest.mark.slow
def test_shipped_data_found_from_an_installed_wheel(tmp_path):
    """Build a wheel, install it into a fresh target dir, and locate the data from there."""
    pytest.importorskip("hatchling")
    wheel_dir = tmp_path / "wheel"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                    "-q", "-w", str(wheel_dir), str(ROOT)], check=True)
    target = tmp_path / "site"
    wheel = next(wheel_dir.glob("*.whl"))
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target",
                    str(target), str(wheel)], check=True)
    code = ("import mbcdr_pin.config.resources as r; p = r.default_cables(); u = r.default_urdf(); "
            "print(p); print(u); assert 'site' in str(p) and u.is_file()")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, check=True,
                         capture_output=True, text=True, env={"PYTHONPATH": str(target)})
    assert "_data" in out.stdout
