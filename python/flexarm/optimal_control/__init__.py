"""Optimal control from the model (docs/optimal_control.md): planned rest-to-rest moves under limits
(:func:`plan_move`) and nonlinear model-predictive control (:class:`NMPC`).

Needs CasADi (``pip install 'flexarm[casadi]'``, which ships IPOPT); importing this module does not.
"""

from ._common import PlanningError
from ._plan import MoveResult, plan_move
from ._nmpc import NMPC, ClosedLoop, closed_loop

__all__ = ["PlanningError", "MoveResult", "plan_move", "NMPC", "ClosedLoop", "closed_loop"]
