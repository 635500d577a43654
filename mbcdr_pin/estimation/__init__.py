"""State estimation: the chain's posture and rate from the sensors (encoders, load cells).

* :class:`ForwardKinematicsEstimator` (``forward_kinematics.py``): Gauss-Newton on the
  cable lengths that the winch encoders and the load cells' stretch imply.
"""

from .forward_kinematics import EXACT_STEP, TAUT_TENSION, ForwardKinematicsEstimator

__all__ = ["EXACT_STEP", "TAUT_TENSION", "ForwardKinematicsEstimator"]
