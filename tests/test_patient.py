"""The patient URDF: de Leva (1996) scaling, loaders, sign convention, the pendulum."""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from mbcdr_pin.exceptions import ConfigError
from mbcdr_pin.model.anthropometry import DE_LEVA_1996, REFERENCE_SUBJECTS, leg_parameters
from mbcdr_pin.model.patient import DEFAULT_PATIENT, JOINT_LIMITS_DEG, make_patient_urdf

URDF_DIR = Path(__file__).resolve().parents[1] / "urdf"
SEGMENT_OF_JOINT = {"hip": "thigh", "knee": "shank", "ankle": "foot"}

# (height [m], mass [kg], sex): two patients of each sex.
PATIENTS = [(1.75, 75.0, "male"), (1.92, 98.0, "male"),
            (1.58, 52.0, "female"), (1.70, 68.5, "female")]


def _model(xml: str) -> pin.Model:
    return pin.buildModelFromXML(xml)


def _placement(model: pin.Model, data: pin.Data, q: np.ndarray, frame: str) -> np.ndarray:
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId(frame)].translation.copy()


def test_table_matches_published_values() -> None:
    """Spot checks typed from de Leva (1996) Table 4, independent of the module."""
    male, female = DE_LEVA_1996["male"], DE_LEVA_1996["female"]
    assert male["thigh"].mass_frac == pytest.approx(0.1416)
    assert male["shank"].com_frac == pytest.approx(0.4459)
    assert male["foot"].r_trans == pytest.approx(0.245)
    assert female["thigh"].length_ref == pytest.approx(0.3685)
    # the lateral-malleolus row (not the ankle-joint-centre row: 43.52 %, 26.7/26.3/9.2 %)
    assert female["shank"].com_frac == pytest.approx(0.4416)
    assert (female["shank"].r_sag, female["shank"].r_trans,
            female["shank"].r_long) == pytest.approx((0.271, 0.267, 0.093))
    assert sum(r.mass_frac for r in male.values()) == pytest.approx(0.1986)
    assert sum(r.mass_frac for r in female.values()) == pytest.approx(0.2088)
    assert REFERENCE_SUBJECTS["male"].stature == 1.741
    assert REFERENCE_SUBJECTS["female"].mass == 61.9


@pytest.mark.parametrize(("height", "mass", "sex"), PATIENTS)
def test_segments_follow_the_table(height: float, mass: float, sex: str) -> None:
    model = _model(make_patient_urdf(height, mass, sex))
    rows, ref = DE_LEVA_1996[sex], REFERENCE_SUBJECTS[sex]
    length = {s: rows[s].length_ref / ref.stature * height for s in rows}
    leg = leg_parameters(height, mass, sex)

    for joint, seg in SEGMENT_OF_JOINT.items():
        inertia = model.inertias[model.getJointId(joint)]
        row = rows[seg]
        assert inertia.mass == pytest.approx(row.mass_frac * mass, rel=1e-12)
        # Iyy about the flexion axis uses de Leva's TRANSVERSE radius of gyration
        assert inertia.inertia[1, 1] == pytest.approx(
            row.mass_frac * mass * (row.r_trans * length[seg]) ** 2, rel=1e-12)
    assert model.jointPlacements[model.getJointId("knee")].translation == pytest.approx(
        [0.0, 0.0, -length["thigh"]], abs=1e-12)
    assert model.jointPlacements[model.getJointId("ankle")].translation == pytest.approx(
        [0.0, 0.0, -length["shank"]], abs=1e-12)

    lever = {seg: model.inertias[model.getJointId(j)].lever
             for j, seg in SEGMENT_OF_JOINT.items()}
    for seg in ("thigh", "shank"):
        assert lever[seg] == pytest.approx([0, 0, -rows[seg].com_frac * length[seg]],
                                           abs=1e-12)
    # foot: de Leva's CoM is measured from the HEEL along heel -> toe tip
    data = model.createData()
    q0 = pin.neutral(model)
    heel, toe = (_placement(model, data, q0, f) for f in ("heel", "toe"))
    ankle = data.oMi[model.getJointId("ankle")].translation
    assert toe[0] - heel[0] == pytest.approx(length["foot"], rel=1e-12)
    assert (ankle + lever["foot"] - heel)[0] == pytest.approx(
        rows["foot"].com_frac * length["foot"], rel=1e-12)
    assert heel[2] == pytest.approx(ankle[2] - leg.ankle_height, abs=1e-12)
    # the extended foot clears the floor by 5 cm
    assert heel[2] == pytest.approx(0.05, abs=1e-12)

    total = sum(model.inertias[i].mass for i in range(1, model.njoints))
    assert total == pytest.approx(sum(r.mass_frac for r in rows.values()) * mass, rel=1e-12)


@pytest.mark.parametrize(("height", "mass", "sex"), PATIENTS)
def test_loads_and_mass_matrix_is_spd(height: float, mass: float, sex: str,
                                      tmp_path: Path) -> None:
    path = tmp_path / "leg.urdf"
    xml = make_patient_urdf(height, mass, sex, path=path)
    assert path.read_text(encoding="utf-8") == xml
    model = pin.buildModelFromUrdf(str(path))
    assert model.nq == model.nv == 3
    assert list(model.names)[1:] == ["hip", "knee", "ankle"]
    assert all("Revolute" in j.shortname() or j.shortname() == "JointModelRY"
               for j in list(model.joints)[1:])
    robot = yourdfpy.URDF.load(str(path))
    assert robot.actuated_joint_names == ["hip", "knee", "ankle"]
    assert {j.type for j in robot.robot.joints} == {"revolute", "fixed"}
    assert yourdfpy.URDF.load(io.BytesIO(xml.encode())).robot == robot.robot

    data = model.createData()
    rng = np.random.default_rng(20240601)
    q_all = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit, size=(20, 3))
    for q in q_all:
        m = pin.crba(model, data, q)
        m = np.triu(m) + np.triu(m, 1).T
        assert np.allclose(m, m.T)
        assert np.linalg.eigvalsh(m).min() > 0.0


def test_limits_in_radians() -> None:
    model = _model(make_patient_urdf(**DEFAULT_PATIENT))
    lower, upper = np.deg2rad(np.array(list(JOINT_LIMITS_DEG.values()))).T
    assert model.lowerPositionLimit == pytest.approx(lower)
    assert model.upperPositionLimit == pytest.approx(upper)
    assert model.lowerPositionLimit == pytest.approx(np.deg2rad([-30, -5, -50]))
    assert model.upperPositionLimit == pytest.approx(np.deg2rad([120, 140, 25]))


def test_sign_convention() -> None:
    leg = leg_parameters(1.75, 75.0, "male")
    model = _model(make_patient_urdf(**DEFAULT_PATIENT))
    data = model.createData()
    ankle_id, knee_id = model.getJointId("ankle"), model.getJointId("knee")

    def ankle_and_knee(q: list[float]) -> tuple[np.ndarray, np.ndarray]:
        pin.forwardKinematics(model, data, np.array(q))
        return data.oMi[ankle_id].translation.copy(), data.oMi[knee_id].translation.copy()

    a0, k0 = ankle_and_knee([0.0, 0.0, 0.0])
    a, _ = ankle_and_knee([0.3, 0.0, 0.0])  # hip flexion: the foot moves forward
    assert a[0] - a0[0] == pytest.approx((leg.thigh.length + leg.shank.length)
                                         * math.sin(0.3))
    a, k = ankle_and_knee([0.0, 0.3, 0.0])  # knee flexion: the shank swings backward
    assert k == pytest.approx(k0)
    assert a[0] - k[0] == pytest.approx(-leg.shank.length * math.sin(0.3))
    toe0 = _placement(model, data, np.zeros(3), "toe")
    toe = _placement(model, data, np.array([0.0, 0.0, 0.3]), "toe")  # dorsiflexion
    assert toe[2] > toe0[2] + 0.01


def test_side_mirrors_only_the_hip_offset() -> None:
    right = _model(make_patient_urdf(1.7, 70.0, "female", side="right"))
    left = _model(make_patient_urdf(1.7, 70.0, "female", side="left"))
    hip_r, hip_l = (m.jointPlacements[1].translation for m in (right, left))
    assert hip_r[1] < 0.0 < hip_l[1]
    assert hip_l == pytest.approx(hip_r * [1.0, -1.0, 1.0])
    for i in range(2, right.njoints):
        assert right.jointPlacements[i].isApprox(left.jointPlacements[i])
        assert right.inertias[i].isApprox(left.inertias[i])


def test_yourdfpy_and_pinocchio_agree_on_kinematics() -> None:
    xml = make_patient_urdf(**DEFAULT_PATIENT)
    model = _model(xml)
    data = model.createData()
    robot = yourdfpy.URDF.load(io.BytesIO(xml.encode()))
    q = np.array([0.4, 0.9, -0.2])
    robot.update_cfg(q)
    for frame in ("thigh", "shank", "foot", "heel", "toe"):
        expected = robot.get_transform(frame, "pelvis")[:3, 3]
        assert _placement(model, data, q, frame) == pytest.approx(expected, abs=1e-12)


def test_shipped_default_patient_is_reproducible() -> None:
    shipped = URDF_DIR / "lower_limb.urdf"
    xml = make_patient_urdf(**DEFAULT_PATIENT)
    assert yourdfpy.URDF.load(str(shipped)).robot == \
        yourdfpy.URDF.load(io.BytesIO(xml.encode())).robot
    a, b = pin.buildModelFromUrdf(str(shipped)), _model(xml)
    assert a.name == b.name and a.nq == b.nq and list(a.names) == list(b.names)
    for i in range(1, a.njoints):
        assert a.jointPlacements[i].isApprox(b.jointPlacements[i], 1e-12)
        assert a.inertias[i].isApprox(b.inertias[i], 1e-12)
    assert [f.name for f in a.frames] == [f.name for f in b.frames]
    for fa, fb in zip(a.frames, b.frames, strict=True):
        assert fa.placement.isApprox(fb.placement, 1e-12)


@pytest.mark.parametrize("theta", [-2.0, -0.7, 0.0, 0.3, 1.0, math.pi / 2, 2.5])
def test_pendulum_against_analytic_values(theta: float) -> None:
    model = pin.buildModelFromUrdf(str(URDF_DIR / "pendulum.urdf"))
    data = model.createData()
    q = np.array([theta])
    m_link, l_c, i_yy = 1.0, 0.5, 0.02
    g = -model.gravity.linear[2]
    assert g == pytest.approx(9.81)
    assert pin.crba(model, data, q)[0, 0] == pytest.approx(m_link * l_c**2 + i_yy)
    assert pin.crba(model, data, q)[0, 0] == pytest.approx(0.27)
    tau_g = pin.computeGeneralizedGravity(model, data, q)[0]
    assert tau_g == pytest.approx(m_link * g * l_c * math.sin(theta), abs=1e-12)
    tip = _placement(model, data, q, "tip")  # theta > 0 swings toward +x
    assert tip == pytest.approx([math.sin(theta), 0.0, -math.cos(theta)], abs=1e-12)


@pytest.mark.parametrize(("kwargs", "key", "value"), [
    ({"height": 0.5}, "height", 0.5),
    ({"height": 3.0}, "height", 3.0),
    ({"mass": 10.0}, "mass", 10.0),
    ({"mass": 300.0}, "mass", 300.0),
    ({"sex": "x"}, "sex", "x"),
    ({"side": "middle"}, "side", "middle"),
])
def test_bad_inputs_raise_config_error(kwargs: dict, key: str, value: object) -> None:
    args = {**DEFAULT_PATIENT, **kwargs}
    with pytest.raises(ConfigError) as info:
        make_patient_urdf(**args)
    assert info.value.key == key
    assert info.value.value == value
    assert key in str(info.value) and repr(value) in str(info.value)
