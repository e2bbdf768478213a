"""Optimal control from the model (docs/optimal_control.md): planned rest-to-rest moves under limits
(:func:`plan_move`), nonlinear model-predictive control (:class:`NMPC`) and the torques that put the
deflected tip on a path (:func:`tip_inverse_dynamics`).

Needs CasADi (``pip install 'flexarm[casadi]'``, which ships IPOPT); importing this module does not.
"""

from ._common import PlanningError
from ._plan import MoveResult, plan_move
from ._nmpc import NMPC, ClosedLoop, closed_loop
from ._tip_inverse import TipInverseResult, tip_inverse_dynamics
from ._estimation import EKF

__all__ = ["PlanningError", "MoveResult", "plan_move", "NMPC", "ClosedLoop", "closed_loop", "TipInverseResult",
           "tip_inverse_dynamics", "EKF"]
