"""Field names, shapes and units of a run's arrays (data only).

Every layer that names a recorded field (the recorder, the result file, the metrics,
the figures, the CSV export) reads them here.
"""

from __future__ import annotations

from typing import Final

__all__ = ["CONVERGENCE_TOL", "FIELDS", "PATIENT_FIELDS", "ROUTED_FIELDS", "SLACK_TENSION",
           "UNITS", "field_shape"]

#: Threshold of the convergence time: ``max_j |q_j - q_d,j|`` below it [rad].
CONVERGENCE_TOL: Final = 1e-3

#: A tick counts as slack when any actual tension is below this [N]; the metrics and
#: the playback's grey cables share it.
SLACK_TENSION = 1.0

#: Array fields, with their shape in terms of K samples, n joints and m cables.
FIELDS: dict[str, str] = {
    "t": "K",             # time [s]
    "theta": "K,n",       # joint angles [rad]
    "dtheta": "K,n",      # joint rates [rad/s]
    "theta_d": "K,n",     # desired joint angles [rad]
    "q": "K,m",           # winch angles, true [rad]
    "dq": "K,m",          # winch rates, true [rad/s]
    "q_d": "K,m",         # desired winch angles [rad]
    "dq_d": "K,m",        # desired winch rates [rad/s]
    "q_task": "K,m",      # the task's winch reference, never re-planned [rad]
    "q_meas": "K,m",      # winch angles as the encoders report them [rad]
    "tau": "K,m",         # motor torques after saturation [N m]
    "T": "K,m",           # actual cable tensions in the plant [N]
    "T_meas": "K,m",      # cable tensions as the load cells report them [N]
    "T_d": "K,m",         # planned tensions (tension QP on the reference) [N]
    "s": "K,m",           # sliding variable s = de + lambda e [rad/s]
    "e": "K,m",           # winch-angle error e = q_meas - q_d [rad]
    "theta_hat": "K,n",   # the controller's estimate of theta (estimating controllers)
    "dtheta_hat": "K,n",  # the controller's estimate of dtheta (estimating controllers)
    "ee": "K,3",          # end-effector frame origin, actual [m] (with end_effector:)
    "ee_d": "K,3",        # end-effector frame origin, desired [m] (with end_effector:)
    "attach": "K,m,3",    # cable attachment points B_j in the world [m]
    "status": "K",        # tension solver status per tick: 0 optimal, 1 infeasible
    "safety_state": "K",  # the supervisor's state (mbcdr_pin.safety.supervisor.STATES)
}

#: The fields a run has only with an active patient (sim.active_patient) or a controller
#: with a momentum observer (docs/patient.md); ``path_distance`` only with the path mode.
PATIENT_FIELDS: dict[str, str] = {
    "tau_patient": "K,n",   # the patient's own joint torque, true [N m]
    "theta_intent": "K,n",  # the patient's intended joint angles [rad]
    "tau_cables": "K,n",    # the cables' joint torque J_c(theta)^T T, true [N m]
    "tau_int": "K,n",       # the same from the estimate and the load cells [N m]
    "tau_obs": "K,n",       # the momentum observer's residual (the patient's torque) [N m]
    "path_distance": "K,1",  # the path mode: the end effector's distance to the path, true [m]
}


#: The fields a run has only when its robot has routed cables (docs/routing.md), with
#: their shapes in terms of K samples and G guides.
ROUTED_FIELDS: dict[str, str] = {
    "guides": "K,G,3",    # the routed cables' guides in the world [m], as guide_cables says
}

def field_shape(name: str) -> str:
    """The shape of a field of :data:`FIELDS`, :data:`ROUTED_FIELDS` or
    :data:`PATIENT_FIELDS` ("" for a name none of them holds)."""
    return FIELDS.get(name) or ROUTED_FIELDS.get(name) or PATIENT_FIELDS.get(name, "")


#: Units of the fields (joint units are for revolute joints; m for prismatic ones).
UNITS: dict[str, str] = {
    "t": "s", "theta": "rad", "dtheta": "rad/s", "theta_d": "rad", "q": "rad", "dq": "rad/s",
    "q_d": "rad", "dq_d": "rad/s", "q_task": "rad", "q_meas": "rad",
    "T_meas": "N", "theta_hat": "rad", "dtheta_hat": "rad/s", "tau": "N m", "T": "N", "T_d": "N",
    "s": "rad/s", "e": "rad", "ee": "m", "ee_d": "m", "attach": "m", "guides": "m",
    "status": "", "safety_state": "", "tau_patient": "N m", "theta_intent": "rad",
    "tau_cables": "N m", "tau_int": "N m", "tau_obs": "N m", "path_distance": "m",
}
