"""The linear state-space model of an arm (from its exact linearisation)."""

from __future__ import annotations

from typing import Mapping

import numpy as np
from .sensors import SENSORS, sensor_matrix

# ---------------------------------------------------------------------------
# Linear state-space model
# ---------------------------------------------------------------------------


def state_space(arm, q=None, tau=None, outputs: str = "state") -> dict[str, np.ndarray]:
    """Linearised model ẋ = A x + B u, y = C x + D u about (q, q̇ = 0, τ).

    x = (q − q0, q̇) (2N), u = τ − τ0 (n) (``arm.linearize``). outputs:
    "state" (C = I), "joints" (hub angles θ) or "tips" (hub angles, then the
    tip deflections w_i(l_i) = Σ_j φ_ij(l_i) δ_ij of docs/theory.md §6, with the
    tip values φ_ij(l_i) of the solved modes).
    Returns {"A", "B", "C", "D", "state_names", "output_names"}.
    """
    A, B = arm.linearize(q=q, tau=tau)
    A, B = np.asarray(A, dtype=float), np.asarray(B, dtype=float)
    N, n = arm.dof, arm.n_links
    names = [f"q[{k}]" for k in range(N)] + [f"qd[{k}]" for k in range(N)]
    if outputs == "state":
        C = np.eye(2 * N)
        out_names = names
    elif outputs == "joints":
        C = np.zeros((n, 2 * N))
        C[:, :n] = np.eye(n)
        out_names = [f"theta[{i}]" for i in range(n)]
    elif outputs == "tips":
        C = np.zeros((2 * n, 2 * N))
        C[:n, :n] = np.eye(n)
        for i in range(n):
            k0 = arm.mode_index(i)
            C[n + i, k0:k0 + arm.mode_count(i)] = np.asarray(arm.modes(i).tip_value)
        out_names = [f"theta[{i}]" for i in range(n)] + [f"tip[{i}]" for i in range(n)]
    else:
        raise ValueError(f"outputs = {outputs!r} is invalid: expected 'state', 'joints' or 'tips'")
    D = np.zeros((C.shape[0], n))
    return {"A": A, "B": B, "C": C, "D": D, "state_names": names, "output_names": out_names}



def to_control(ss: Mapping[str, np.ndarray]):
    """A :class:`control.StateSpace` from :func:`state_space` (needs the control package)."""
    try:
        import control
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise ImportError("to_control needs the python-control package: pip install 'flexarm[control]'") from err
    return control.StateSpace(ss["A"], ss["B"], ss["C"], ss["D"])
