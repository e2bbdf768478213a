"""Rest-to-rest move of the De Luca & Siciliano (1991) arm with least residual vibration.

A fixed horizon T is split into K intervals of piecewise-constant joint
torques U (K × 2), bounded by |τ_i| ≤ bound_i. Starting at rest and straight,
the arm must end at the target joint angles at rest (θ(T) = θ*, θ̇(T) = 0,
equality constraints), and the optimiser minimises the residual vibration
energy at T,

    E = ½ δ̇ᵀ M_δδ(q*) δ̇ + ½ δᵀ K_δ δ,

(the modal block of the mass matrix at the target configuration). SciPy's
SLSQP gets the exact gradients of E and of the constraints from one rollout
with sensitivities, ∂x_K/∂U (``Arm.rollout``, docs/theory.md §14): no
differences. The baseline is the bang-bang move of the preset (+a_i for T/2,
then −a_i), which defines the target θ*; the optimiser may use 1.25 a_i.

    python examples/optimal_move.py [optimal_move.png]

prints the residual energies and writes a figure of the tip deflections and
the torques of both moves (and 1 s of free motion after T).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

import flexarm

PRESET = "deluca-siciliano-1991"


class Move:
    """The optimisation problem on K intervals over [0, T]."""

    def __init__(self, arm=None, intervals: int = 30, horizon: float = 2.0, amplitude=(0.1, 0.02),
                 bound_factor: float = 1.25):
        self.arm = arm if arm is not None else flexarm.Arm.from_toml(PRESET)
        self.K, self.T = intervals, horizon
        self.dt = horizon / intervals
        self.N, self.n = self.arm.dof, self.arm.n_links
        self.x0 = np.zeros(2 * self.N)
        self.amplitude = np.asarray(amplitude, dtype=float)
        self.bound = bound_factor * self.amplitude
        self.U_bang = self.bang_bang()
        self.target = self.rollout(self.U_bang)[-1][: self.n]  # where bang-bang goes
        n = self.n
        self.M_dd = self.arm.mass_matrix(np.concatenate([self.target, np.zeros(self.N - n)]))[n:, n:]
        self.K_d = np.diag(self.arm.stiffness_matrix())[n:]

    def bang_bang(self):
        U = np.empty((self.K, self.n))
        half = self.K // 2
        U[:half], U[half:] = self.amplitude, -self.amplitude
        return U

    def rollout(self, U, sensitivities=False):
        return self.arm.rollout(self.x0, np.reshape(U, (self.K, self.n)), self.dt, sensitivities=sensitivities)

    def energy(self, x):
        """Residual vibration energy of the state x and its gradient in x."""
        N, n = self.N, self.n
        d, dd = x[n:N], x[N + n:]
        g = np.zeros(2 * N)
        g[n:N] = self.K_d * d
        g[N + n:] = self.M_dd @ dd
        return 0.5 * dd @ self.M_dd @ dd + 0.5 * d @ (self.K_d * d), g

    # SLSQP callbacks (one rollout per new U, cached).
    def _eval(self, u):
        if getattr(self, "_u", None) is None or not np.array_equal(u, self._u):
            states, _, dU = self.rollout(u, sensitivities=True)
            self._u, self._x, self._dU = u.copy(), states[-1], dU
        return self._x, self._dU

    def objective(self, u):
        x, dU = self._eval(u)
        e, g = self.energy(x)
        return e, dU.T @ g  # ∂E/∂U (flattened row by row, as U.ravel())

    def constraints(self, u):
        x, _ = self._eval(u)
        N, n = self.N, self.n
        return np.concatenate([x[:n] - self.target, x[N:N + n]])

    def constraints_jacobian(self, u):
        _, dU = self._eval(u)
        N, n = self.N, self.n
        return np.vstack([dU[:n], dU[N:N + n]])

    def solve(self, maxiter: int = 200):
        scale = self.energy(self.rollout(self.U_bang)[-1])[0]  # keep the objective O(1) for SLSQP
        res = minimize(lambda u: tuple(v / scale for v in self.objective(u)), self.U_bang.ravel(), jac=True,
                       method="SLSQP", bounds=[(-b, b) for _ in range(self.K) for b in self.bound],
                       constraints=[{"type": "eq", "fun": self.constraints, "jac": self.constraints_jacobian}],
                       options={"maxiter": maxiter, "ftol": 1e-12})
        return res.x.reshape(self.K, self.n), res

    def tip_history(self, U, after: float = 1.0, refine: int = 10):
        """Times and tip deflections (samples × links) under U, then `after` s with τ = 0."""
        extra = int(round(after / self.dt))
        fine = np.repeat(np.vstack([np.reshape(U, (self.K, self.n)), np.zeros((extra, self.n))]), refine, axis=0)
        states = self.arm.rollout(self.x0, fine, self.dt / refine, sensitivities=False)
        t = np.arange(states.shape[0]) * self.dt / refine
        tips = np.array([[self.arm.tip_deflection(x[: self.N], i) for i in range(self.n)] for x in states])
        return t, tips


def plot(move, U_opt, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(11, 6.5), sharex=True)
    t_u = np.arange(move.K + 1) * move.dt
    for U, label, style in [(move.U_bang, "bang-bang", "C0"), (U_opt, "least residual vibration", "C3")]:
        t, tips = move.tip_history(U)
        for i in range(move.n):
            ax[0, i].plot(t, 1e3 * tips[:, i], style, label=label)
            ax[1, i].step(t_u, np.append(U[:, i], U[-1, i]), style, where="post", label=label)
    for i in range(move.n):
        ax[0, i].set_title(f"link {i}")
        ax[0, i].set_ylabel("tip deflection [mm]")
        ax[1, i].set_ylabel(f"τ_{i} [N m]")
        ax[1, i].set_xlabel("t [s]")
        ax[1, i].axhline(move.bound[i], color="grey", lw=0.5)
        ax[1, i].axhline(-move.bound[i], color="grey", lw=0.5)
        for a in ax[:, i]:
            a.axvline(move.T, color="grey", ls=":", lw=0.8)
    ax[0, 0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return Path(path)


def main(argv):
    out = argv[1] if len(argv) > 1 else "optimal_move.png"
    move = Move()
    U_opt, res = move.solve()
    e_bang = move.energy(move.rollout(move.U_bang)[-1])[0]
    x_opt = move.rollout(U_opt)[-1]
    print(f"target joint angles {move.target} rad; SLSQP: {res.message} ({res.nit} iterations)")
    print(f"residual vibration energy: bang-bang {e_bang:.3e} J, optimised {move.energy(x_opt)[0]:.3e} J")
    print(f"constraint violation of the optimised move: {np.abs(move.constraints(U_opt.ravel())).max():.1e}")
    print(f"wrote {plot(move, U_opt, out)}")


if __name__ == "__main__":
    main(sys.argv)
