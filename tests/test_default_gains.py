"""The default gains' limb modes (``control.gains.limb_modes``) and the joint loop's bound
(``control.smc_reentry.default_joint_gains``), checked against an independent formulation.

The independent modes: the stiffness the held cables give the limb, by central
differences of the plant's own cable law (``Plant.tensions``, the joint torque
``J_c^T T``, ``J_c = -d rho / d theta``) at fixed winch angles, the cables stretched by a
micrometre so that the tension's geometric stiffness is negligible; the inertia from
Pinocchio's kinetic energy (a different algorithm than the CRBA ``mass_matrix`` uses) by
polarisation; the modes from the eigenvalues of ``M^-1 K`` with numpy.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import random_configs
from problems import generic_robot, leg_robot

from mbcdr_pin.control.gains import limb_modes, model_gains
from mbcdr_pin.control.smc_reentry import default_joint_gains
from mbcdr_pin.sim.plant import Plant

#: the stretch of every cable at the posture [m]: tensions of k * 1e-6, tens of mN
STRETCH = 1e-6


def _independent_modes(plant: Plant, theta: np.ndarray) -> np.ndarray:
    robot = plant.robot
    n = robot.n_dof
    rho = robot.cable_lengths(theta)
    q = (rho - plant.rho0 - STRETCH) / plant.r          # the winches that give the stretch

    def torque(th: np.ndarray) -> np.ndarray:
        T = plant.tensions(plant.pack(th, np.zeros(n), q, np.zeros(robot.n_cables)))
        return robot.cable_jacobian(th).T @ T            # the cables' joint torque

    h = 1e-7
    K = np.zeros((n, n))
    for i in range(n):
        e = np.zeros(n)
        e[i] = h
        K[:, i] = -(torque(theta + e) - torque(theta - e)) / (2 * h)

    def kinetic(v: np.ndarray) -> float:
        x = plant.pack(theta, v, q, np.zeros(robot.n_cables))
        return plant.energy_terms(x)["chain_kinetic"]

    M = np.zeros((n, n))
    eye = np.eye(n)
    for i in range(n):
        M[i, i] = 2.0 * kinetic(eye[i])
    for i in range(n):
        for j in range(i + 1, n):
            M[i, j] = M[j, i] = kinetic(eye[i] + eye[j]) - 0.5 * (M[i, i] + M[j, j])
    w2 = np.linalg.eigvals(np.linalg.solve(M, 0.5 * (K + K.T))).real
    return np.sqrt(np.sort(np.maximum(w2, 0.0)))


@pytest.mark.parametrize("name", ["leg", "leg4_abduction", "arm2_6c", "leg5_routed"])
def test_limb_modes_against_the_plant_by_differences(name, rng):
    robot = leg_robot() if name == "leg" else generic_robot(name)
    plant = Plant(robot, kernel="reference")
    for th in [robot.home, *random_configs(robot, rng, 3)]:
        np.testing.assert_allclose(limb_modes(robot, th), _independent_modes(plant, th),
                                   rtol=1e-4)


def test_the_surface_follows_the_lowest_mode_at_home():
    for robot in (leg_robot(), generic_robot("leg4_abduction"), generic_robot("arm_yup")):
        w = _independent_modes(Plant(robot, kernel="reference"), robot.home)[0]
        lam = model_gains(robot, 1e-3)[0].lam
        assert np.allclose(lam, min(w / math.sqrt(6.0), 1.0 / 12e-3), rtol=1e-4)


def test_the_surface_is_not_slowed_by_a_biarticular_cable():
    # the routed leg's hamstring alone reflects 17 kg (its own sqrt(k/m_ref) is 54 rad/s),
    # but with the four other cables the limb's lowest mode is above the shipped leg's
    routed, leg = generic_robot("leg5_routed"), leg_robot()
    assert float(model_gains(routed)[0].lam[0]) >= float(model_gains(leg)[0].lam[0])


def test_the_joint_loop_is_bounded_by_the_softest_posture_of_the_task(rng):
    robot = generic_robot("leg4_abduction")
    gains = model_gains(robot, 1e-3)[0]
    lam = float(np.min(gains.lam))
    plant = Plant(robot, kernel="reference")
    postures = np.array(random_configs(robot, rng, 6))
    ref = SimpleNamespace(theta=postures)                # every row is sampled (6 < 100)
    w_min = min(_independent_modes(plant, th)[0] for th in postures)
    g = default_joint_gains(robot, gains, ref)
    assert g.omega == pytest.approx(min(lam, w_min / math.sqrt(6.0)), rel=1e-4)
    assert g.d_min == pytest.approx(4.0 / lam)
    # without a reference, the home posture alone
    w_home = _independent_modes(plant, robot.home)[0]
    assert default_joint_gains(robot, gains).omega == pytest.approx(
        min(lam, w_home / math.sqrt(6.0)), rel=1e-4)
