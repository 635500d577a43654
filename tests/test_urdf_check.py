"""Tests of the URDF checks (``urdf_check``): one small generated URDF per rule."""

from __future__ import annotations

import importlib.metadata
import logging
import os
from pathlib import Path

import pinocchio
import pytest
from conftest import ROOT
from lxml import etree

from mbcdr_pin.exceptions import ConfigError
from mbcdr_pin.model import urdf_check

load_urdf_model = urdf_check.load_urdf_model
missing_meshes = urdf_check.missing_meshes
validate_urdf = urdf_check.validate_urdf


# --------------------------------------------------------------------------------------
# A small leg: base -hip-> thigh -knee-> shank -fixed-> tip (a massless frame)
# --------------------------------------------------------------------------------------
def inertial(mass: str = "2.0", ixx: str = "0.02", iyy: str = "0.02", izz: str = "0.004",
             ixy: str = "0", ixz: str = "0", iyz: str = "0") -> str:
    return (f'<inertial><origin xyz="0 0 -0.2" rpy="0 0 0"/><mass value="{mass}"/>'
            f'<inertia ixx="{ixx}" ixy="{ixy}" ixz="{ixz}" iyy="{iyy}" iyz="{iyz}" '
            f'izz="{izz}"/></inertial>')


BOX = '<visual><geometry><box size="0.1 0.1 0.4"/></geometry></visual>'


def joint(name: str, parent: str, child: str, kind: str = "revolute",
          limit: str | None = '<limit lower="-1.0" upper="2.0" effort="100" velocity="10"/>',
          extra: str = "") -> str:
    body = f'<parent link="{parent}"/><child link="{child}"/>' \
           f'<origin xyz="0 0 -0.4" rpy="0 0 0"/>'
    if kind != "fixed":
        body += '<axis xyz="0 1 0"/>'
    if limit and kind not in ("fixed",):
        body += limit
    return f'<joint name="{name}" type="{kind}">{body}{extra}</joint>'


def leg(thigh: str | None = None, shank: str | None = None, hip: str | None = None,
        knee: str | None = None, tip: str = "", more: str = "") -> str:
    """The URDF text of the leg; each argument replaces one element's default."""
    thigh = inertial() + BOX if thigh is None else thigh
    shank = inertial("1.0", "0.01", "0.01", "0.002") + BOX if shank is None else shank
    hip = joint("hip", "base", "thigh") if hip is None else hip
    knee = joint("knee", "thigh", "shank") if knee is None else knee
    return (f'<?xml version="1.0"?>\n<robot name="leg">\n<link name="base"/>\n'
            f'<link name="thigh">{thigh}</link>\n<link name="shank">{shank}</link>\n'
            f'<link name="tip">{tip}</link>\n{hip}\n{knee}\n'
            f'{joint("tip_joint", "shank", "tip", "fixed")}\n{more}</robot>\n')


@pytest.fixture
def write(tmp_path):
    """Write URDF text to a file in tmp_path and return its path."""
    def _write(text: str, name: str = "leg.urdf") -> Path:
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        return path
    return _write


def refused(path: Path, **kwargs) -> ConfigError:
    """The ConfigError that validate_urdf raises (fails if none), checked one line."""
    with pytest.raises(ConfigError) as info:
        validate_urdf(path, **kwargs)
    assert "\n" not in str(info.value)
    assert info.value.file == str(path)
    return info.value


def _erd(suffix: str) -> Path:
    """A file of the installed example-robot-data, from the distribution's file list."""
    dist = importlib.metadata.distribution("example-robot-data")
    for f in dist.files or ():
        if str(f).replace("\\", "/").endswith(suffix):
            return Path(dist.locate_file(f))
    pytest.skip(f"example-robot-data has no {suffix}")


def _shipped_urdfs() -> list[Path]:
    """The shipped URDFs and the generic test models."""
    return sorted((ROOT / "urdf").glob("*.urdf")) + sorted((ROOT / "tests" / "models").glob(
        "*.urdf"))


# --------------------------------------------------------------------------------------
# Accepted
# --------------------------------------------------------------------------------------
def test_the_leg_is_accepted_and_pinocchio_agrees(write):
    path = write(leg())
    validate_urdf(path)
    validate_urdf(path, driven=["hip", "knee"], strict=True)
    model = load_urdf_model(path)
    assert model.nq == 2 and model.inertias[1].mass == pytest.approx(2.0)


def test_massless_frame_link_fixed_to_a_massive_link_is_accepted(write):
    validate_urdf(write(leg(tip="")))  # tip: no <inertial>, fixed to the shank
    validate_urdf(write(leg(tip=inertial("0", "0", "0", "0"))))  # an explicit zero
    model = load_urdf_model(write(leg(tip="")))
    assert model.nq == 2 and model.existFrame("tip")
    # the same massless link on a revolute joint is a moving body without mass
    moving = leg(tip="").replace(joint("tip_joint", "shank", "tip", "fixed"),
                                 joint("tip_joint", "shank", "tip"))
    assert refused(write(moving, "moving.urdf")).key == "link[tip]"


def test_point_mass_and_triangle_violation_accepted_unless_strict(write):
    point = write(leg(shank=inertial("1.0", "0", "0", "0") + BOX), "point.urdf")
    validate_urdf(point)
    assert "not positive definite" in refused(point, strict=True).reason
    flat = write(leg(shank=inertial("1.0", "0.001", "0.001", "0.01")), "flat.urdf")  # pr2-like
    validate_urdf(flat)
    err = refused(flat, strict=True)
    assert err.key == "link[shank].inertial.inertia"
    assert "violate the triangle inequality" in err.reason


def test_massless_helper_link_between_two_axes_is_accepted(write):
    # hip_z -> (a bare link, no inertial and no geometry) -> hip_y -> thigh, as in
    # example-robot-data's human.urdf (left_upperleg_virtual)
    text = leg(hip=joint("hip_z", "base", "helper") + joint("hip_y", "helper", "thigh"),
               more='<link name="helper"/>\n')
    validate_urdf(write(text))
    validate_urdf(write(text), driven=["hip_z", "knee"])  # hip_y locked: merged with thigh
    assert load_urdf_model(write(text)).nq == 3
    # with a geometry it is a segment whose <inertial> was forgotten
    segment = text.replace('<link name="helper"/>', f'<link name="helper">{BOX}</link>')
    err = refused(write(segment, "segment.urdf"))
    assert err.key == "link[helper]" and "has no <inertial>" in err.reason


def test_not_positive_semi_definite_tensor_accepted_on_the_fixed_base(write):
    bad = inertial("1.0", "0.01", "0.01", "0.01", ixy="0.5")
    text = leg().replace('<link name="base"/>', f'<link name="base">{bad}</link>')
    validate_urdf(write(text))
    # principal moments 0.01, 0.01 +- 0.5: the same tensor on a moving link is refused
    err = refused(write(leg(thigh=bad + BOX), "moving.urdf"))
    assert err.key == "link[thigh].inertial.inertia"
    assert "principal moments -0.49" in err.reason


def test_continuous_joint_accepted_when_locked_or_not_driven(write):
    text = leg(knee=joint("knee", "thigh", "shank", "continuous", limit=None))
    validate_urdf(write(text), driven=["hip"])
    validate_urdf(write(text), locked=["knee"])
    assert load_urdf_model(write(text)).nq == 3  # the hip's angle, the knee's (cos, sin)
    assert refused(write(text), driven=["hip", "knee"]).key == "joint[knee]"


def test_zero_limits_accepted_as_urdf_defaults(write):
    # double_pendulum_simple.urdf writes lower="0" upper="0" for joints it drives
    text = leg(knee=joint("knee", "thigh", "shank", limit='<limit effort="1" velocity="1"/>'))
    validate_urdf(write(text))
    model = load_urdf_model(write(text))
    knee = model.joints[model.getJointId("knee")].idx_q
    assert (model.lowerPositionLimit[knee], model.upperPositionLimit[knee]) == (0.0, 0.0)
    # equal bounds that are written (not the defaults) leave the driven knee no range
    still = '<limit lower="0.3" upper="0.3" effort="1" velocity="1"/>'
    path = write(leg(knee=joint("knee", "thigh", "shank", limit=still)), "still.urdf")
    assert refused(path).key.startswith("joint[knee].limit")


def test_mimic_joint_accepted_when_locked_with_its_source(write):
    text = leg(knee=joint("knee", "thigh", "shank", extra='<mimic joint="hip"/>'))
    validate_urdf(write(text), driven=[])
    # its source driven, or itself driven: refused
    assert "mimics driven joint 'hip'" in refused(write(text), driven=["hip"]).reason
    assert refused(write(text), driven=["knee"]).key == "joint[knee].mimic"


def test_shipped_urdfs_pass():
    urdfs = _shipped_urdfs()
    assert len(urdfs) >= 10
    for path in urdfs:
        validate_urdf(path)
        if "caspr_inertia" not in path.name:  # CASPR's literal, nearly singular rod inertia
            validate_urdf(path, strict=True)
        assert load_urdf_model(path).nq >= 1


def test_example_robot_data_human_and_double_pendulum_pass():
    human = _erd("human_description/robots/human.urdf")
    validate_urdf(human)
    validate_urdf(human, driven=["left_hip_Z", "left_knee_Z", "left_ankle_Z"])
    assert load_urdf_model(human).nq == 36
    pendulum = _erd("double_pendulum_description/urdf/double_pendulum_simple.urdf")
    validate_urdf(pendulum)
    validate_urdf(pendulum, driven=["joint1", "joint2"], strict=True)
    assert load_urdf_model(pendulum).nq == 2


# --------------------------------------------------------------------------------------
# Refused: inertia and mass
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("mass", ["nan", "NaN", "inf", "-inf", "", "abc", " 2 ", "1_0"])
def test_mass_not_a_finite_number(write, mass):
    err = refused(write(leg(thigh=inertial(mass) + BOX)))
    assert err.key == "link[thigh].inertial.mass"
    assert err.reason == "expected a finite number"
    assert err.value == " ".join(mass.split())


def test_nan_mass_message(write):
    path = write(leg(thigh=inertial("nan")))
    assert str(refused(path)) == (f"{path}: link[thigh].inertial.mass: expected a finite "
                                  "number (got 'nan')")


def test_negative_mass(write):
    err = refused(write(leg(shank=inertial("-1.0"))))
    assert (err.key, err.reason, err.value) == ("link[shank].inertial.mass", "negative mass",
                                                "-1.0")


@pytest.mark.parametrize("name", ["ixx", "iyy", "izz"])
def test_negative_moment_of_inertia(write, name):
    moments = {"ixx": "0.02", "iyy": "0.02", "izz": "0.004", name: "-0.01"}
    err = refused(write(leg(thigh=inertial("2.0", **moments))))
    assert err.key == f"link[thigh].inertial.inertia.{name}"
    assert (err.reason, err.value) == ("negative moment of inertia", "-0.01")


def test_inertia_component_not_finite_or_missing(write):
    err = refused(write(leg(thigh=inertial("2.0", ixy="nan"))))
    assert err.key == "link[thigh].inertial.inertia.ixy"
    missing = inertial().replace(' ixz="0"', "")
    assert refused(write(leg(thigh=missing))).key == "link[thigh].inertial.inertia.ixz"
    no_tensor = '<inertial><mass value="1"/></inertial>'
    assert refused(write(leg(thigh=no_tensor))).key == "link[thigh].inertial.inertia"


def test_not_positive_semi_definite_on_a_moving_link(write):
    err = refused(write(leg(thigh=inertial("2.0", "0.02", "0.02", "0.004", ixy="0.05"))))
    assert err.key == "link[thigh].inertial.inertia"
    assert err.reason.startswith("the inertia tensor is not positive semi-definite: "
                                 "principal moments -0.03")


def test_triangle_violation_refused_in_strict_mode(write):
    # principal moments 0.01, 0.01, 0.05: no mass distribution has them
    path = write(leg(thigh=inertial("2.0", "0.01", "0.01", "0.05")))
    validate_urdf(path)
    assert "violate the triangle inequality I1 + I2 >= I3" in refused(path, strict=True).reason


def test_moving_link_without_inertial(write):
    path = write(leg(shank=BOX))  # the shank carries only the massless tip
    err = refused(path)
    assert str(err) == (f"{path}: link[shank]: link 'shank' (moved by joint 'knee') has no "
                        "<inertial> (nor the 1 link(s) fixed to it): a moving body needs a "
                        "mass > 0")


def test_moving_link_with_geometry_but_no_inertial_is_refused_even_if_it_carries_mass(write):
    path = write(leg(thigh=BOX))  # forgotten inertial on a real segment
    assert refused(path).reason == ("link 'thigh' (moved by joint 'hip') has no <inertial>: "
                                    "a moving body needs a mass > 0")


def test_moving_body_with_zero_mass(write):
    path = write(leg(shank=inertial("0", "0", "0", "0") + BOX))
    assert "has mass 0" in refused(path).reason


def test_bare_helper_link_carrying_nothing_is_refused(write):
    text = leg(more='<link name="spare"/>' + joint("spare_joint", "base", "spare"))
    assert refused(write(text)).key == "link[spare]"


# --------------------------------------------------------------------------------------
# Refused: joints
# --------------------------------------------------------------------------------------
def test_mimic_joint_refused(write):
    text = leg(knee=joint("knee", "thigh", "shank", extra='<mimic joint="hip" multiplier="1"/>'))
    err = refused(write(text))
    assert err.key == "joint[knee].mimic"
    assert err.reason.startswith("mimic joints are not supported")
    err = refused(write(text), driven=["hip"])  # locked, but its source moves
    assert "mimics driven joint 'hip'" in err.reason


@pytest.mark.parametrize(("lower", "upper"), [("1.0", "-1.0"), ("0.5", "0.5"), ("nan", "1")])
def test_lower_not_below_upper(write, lower, upper):
    limit = f'<limit lower="{lower}" upper="{upper}" effort="100" velocity="10"/>'
    err = refused(write(leg(knee=joint("knee", "thigh", "shank", limit=limit))))
    assert err.key.startswith("joint[knee].limit")


def test_revolute_joint_needs_a_limit_with_effort_and_velocity(write):
    err = refused(write(leg(knee=joint("knee", "thigh", "shank", limit=None))))
    assert err.key == "joint[knee].limit"
    no_effort = '<limit lower="-1" upper="1" velocity="10"/>'
    err = refused(write(leg(knee=joint("knee", "thigh", "shank", limit=no_effort))))
    assert err.key == "joint[knee].limit.effort"


def test_continuous_joint_refused_when_driven(write):
    text = leg(knee=joint("knee", "thigh", "shank", "continuous", limit=None))
    for kwargs in ({}, {"driven": ["hip", "knee"]}):
        err = refused(write(text), **kwargs)
        assert err.key == "joint[knee]"
        assert err.reason.startswith("a continuous joint cannot be driven: it has two "
                                     "coordinates (cos, sin) and no position limits")


@pytest.mark.parametrize("kind", ["planar", "floating"])
def test_planar_and_floating_joints_refused_when_driven(write, kind):
    text = leg(knee=joint("knee", "thigh", "shank", kind, limit=None))
    assert refused(write(text)).reason.startswith(f"a {kind} joint cannot be driven")
    validate_urdf(write(text), driven=["hip"])


def test_zero_or_nan_axis(write):
    for axis in ("0 0 0", "nan 1 0", "0 1"):
        text = leg().replace('<axis xyz="0 1 0"/>', f'<axis xyz="{axis}"/>', 1)
        assert refused(write(text)).key == "joint[hip].axis.xyz"


def test_driven_and_locked_names(write):
    path = write(leg())
    assert "no joint named 'ankle'" in refused(path, driven=["hip", "ankle"]).reason
    assert refused(path, driven=["tip_joint"]).reason == "a fixed joint cannot be driven"
    assert "both driven and locked" in refused(path, driven=["hip"], locked=["hip"]).reason


# --------------------------------------------------------------------------------------
# Refused: the XML and the tree
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize(("text", "start"), [
    ('<robot name="r"><link name="a"></robot>', "not well-formed XML at line 1, column "),
    ("", "not well-formed XML"),
    ("<robot", "not well-formed XML"),
    ('<?xml version="1.0"?><sdf version="1.6"/>', "the root element is <sdf>, not <robot>"),
    ('<robot><link name="a"/></robot>', "<robot> needs a name"),
    ('<robot name="r"/>', "the robot has no <link>"),
])
def test_malformed_xml_or_not_a_robot(write, text, start):
    assert refused(write(text)).reason.startswith(start)


def test_external_entities_are_not_read(write, tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("SECRET", encoding="utf-8")
    path = write(f'<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY s SYSTEM '
                 f'"{secret.as_uri()}">]><robot name="r"><link name="a"><visual>&s;'
                 '</visual></link></robot>')
    validate_urdf(path)
    assert b"SECRET" not in etree.tostring(urdf_check._parse(path))


def test_entity_bomb_is_not_expanded(write):
    lol = "".join(f'<!ENTITY l{i} "{f"&l{i - 1};" * 10}">' for i in range(1, 10))
    path = write(f'<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY l0 "lol">{lol}]>'
                 '<robot name="r"><link name="a"><visual>&l9;</visual></link></robot>')
    try:  # libxml2 >= 2.11 refuses the amplification; older ones leave &l9; unexpanded
        validate_urdf(path)
        assert len(etree.tostring(urdf_check._parse(path))) < 10_000  # 10**9 "lol" unread
    except ConfigError as exc:
        assert str(exc).startswith(f"{path}: not well-formed XML at line 1")
        assert "\n" not in str(exc)


@pytest.mark.parametrize(("extra", "key"), [
    (joint("knee2", "thigh", "shank"), "joint[knee2].child"),  # a second parent
    (joint("hip", "base", "tip", "fixed"), "joint[hip]"),  # a name used twice
    (joint("x", "base", "nowhere"), "joint[x].child"),
    ('<joint name="y" type="hinge"><parent link="base"/><child link="z"/></joint>',
     "joint[y].type"),
    ('<link name="loose"/>', "robot"),  # two roots
])
def test_tree_errors(write, extra, key):
    assert refused(write(leg(more=extra))).key == key


# --------------------------------------------------------------------------------------
# Meshes
# --------------------------------------------------------------------------------------
def test_missing_meshes_listed(write, tmp_path):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "thigh.stl").write_bytes(b"solid x\nendsolid x\n")
    pkg = tmp_path / "share" / "my_robot" / "meshes"
    pkg.mkdir(parents=True)
    (pkg / "shank.dae").write_bytes(b"<COLLADA/>")

    def mesh(name: str) -> str:
        return f'<visual><geometry><mesh filename="{name}"/></geometry></visual>'

    thigh = inertial() + mesh("meshes/thigh.stl") + mesh("meshes/gone.stl")
    shank = (inertial("1.0") + mesh("package://my_robot/meshes/shank.dae")
             + '<collision><geometry><mesh filename="package://my_robot/meshes/c.stl"/>'
               '</geometry></collision>'
             + mesh(f"file://{tmp_path}/meshes/thigh.stl") + mesh("http://example.com/x.stl")
             + mesh("meshes/gone.stl"))
    path = write(leg(thigh=thigh, shank=shank))
    validate_urdf(path)  # missing meshes do not matter for the dynamics
    assert missing_meshes(path, [tmp_path / "share"]) == [
        "meshes/gone.stl", "package://my_robot/meshes/c.stl", "http://example.com/x.stl"]
    assert missing_meshes(path, [tmp_path / "share" / "my_robot"]) == [
        "meshes/gone.stl", "package://my_robot/meshes/c.stl", "http://example.com/x.stl"]
    assert "package://my_robot/meshes/shank.dae" in missing_meshes(path, [])


def test_example_robot_data_meshes_resolve():
    human = _erd("human_description/robots/human.urdf")
    share = human.parents[4]  # .../share, which holds the package example-robot-data
    assert missing_meshes(human, [share]) == []
    assert missing_meshes(human, [human.parents[3]]) == []  # the package folder itself
    assert len(missing_meshes(human, [])) >= 10


# --------------------------------------------------------------------------------------
# load_urdf_model
# --------------------------------------------------------------------------------------
def test_load_urdf_model_broken_file_gives_one_line_with_urdfdom_message(write, capfd):
    path = write(leg(knee=joint("knee", "thigh", "shank", limit=None)))
    with pytest.raises(ConfigError) as info:
        load_urdf_model(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{path}: ")
    assert "urdfdom: Joint [knee] is of type REVOLUTE but it does not specify limits" in message
    out, err = capfd.readouterr()
    assert (out, err) == ("", "")
    os.write(2, b"fd 2 is back\n")  # the real standard error is restored
    assert capfd.readouterr().err == "fd 2 is back\n"


def test_load_urdf_model_not_xml(write, capfd):
    with pytest.raises(ConfigError, match=r"Pinocchio cannot build a model: urdfdom: .*XML"):
        load_urdf_model(write("<robot name='r'><link name='a'></robot>"))
    assert capfd.readouterr().err == ""


def test_load_urdf_model_logs_urdfdom_warnings_on_success(write, capfd, caplog):
    path = write(leg(thigh=inertial("nan") + BOX))  # urdfdom drops it, Pinocchio says mass 0
    with caplog.at_level(logging.WARNING, logger=urdf_check.__name__):
        model = load_urdf_model(path)
    assert isinstance(model, pinocchio.Model)
    assert model.inertias[1].mass == 0.0  # why validate_urdf must come first
    assert any("Inertial: mass [nan] is not a float" in r.getMessage() for r in caplog.records)
    assert capfd.readouterr().err == ""
