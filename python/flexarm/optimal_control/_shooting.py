"""The multiple-shooting defects and their exact Jacobian from flexarm's C++ rollout, as a CasADi
callback for IPOPT.

Interval k: Φ(x_k, u_k, h) = `substeps` RK4 steps of h/substeps with u_k held, computed by
``arm.rollout`` together with its exact sensitivities ∂Φ/∂x_k and ∂Φ/∂u_k (docs/theory.md §14).
∂Φ/∂h (only for a free final time) is a central difference of two rollouts in h (relative error
about 1e-9; the exact value needs the stage Jacobians, which the rollout does not return).

Why not the CasADi graph of rk4_step: the SX Jacobian of one interval of the 2-link 2-mode arm with
10 substeps has 1.2 million instructions (86 ms per evaluation on CasADi's virtual machine) and
its generated C with the Hessian is 8.7 MB; the C++ rollout gives the same Jacobian in about 0.5 ms.
"""

from __future__ import annotations

import numpy as np

from ._common import casadi_modules


class Shooting:
    """Defects d_k = Φ(x_k, u_k, h) − x_{k+1} (k = 0..K−1) of the decision vector
    w = (x_0..x_K, u_0..u_{K−1}[, T]) (states first, column by column), h = T/K (or fixed)."""

    def __init__(self, arm, K: int, substeps: int, T_fixed: float | None, checks: int = 1, deflection=None):
        """checks: pieces per interval (substeps a multiple of it); with `deflection` (a casadi.Function
        q → (w (n), ∂w/∂q (n × N))) the tip deflections at the checks − 1 interior piece ends of every
        interval are extra outputs (rows after the defects), with their exact Jacobian by the chain
        rule through the pieces."""
        self.arm, self.K, self.m, self.T_fixed = arm, K, substeps, T_fixed
        self.N, self.n = arm.dof, arm.n_links
        self.nx = 2 * self.N
        self.C = int(checks) if deflection is not None else 1
        if self.m % self.C:
            raise ValueError(f"substeps {self.m} is not a multiple of the check pieces {self.C}")
        self.defl = deflection if self.C > 1 else None
        self.nd = self.n * (self.C - 1)  # deflection rows per interval
        self.nw = self.nx * (K + 1) + self.n * K + (0 if T_fixed is not None else 1)
        self.ng = self.nx * K + self.nd * K
        self._cache_w = None
        if self.defl is not None:
            self._defl_map = self.defl.map(K * (self.C - 1))
        rows, cols = [], []
        nx, n = self.nx, self.n
        ux = nx * (K + 1)

        def dense(r, c0, width):
            rr, cc = np.meshgrid(r, c0 + np.arange(width), indexing="ij")
            rows.append(rr.ravel())
            cols.append(cc.ravel())

        for k in range(K):
            r = k * nx + np.arange(nx)
            dense(r, k * nx, nx)  # A block
            dense(r, ux + k * n, n)  # B block
            rows.append(r)
            cols.append((k + 1) * nx + np.arange(nx))  # −I
            if T_fixed is None:
                rows.append(r)
                cols.append(np.full(nx, self.nw - 1))
        for k in range(K if self.nd else 0):
            r = nx * K + k * self.nd + np.arange(self.nd)
            dense(r, k * nx, nx)
            dense(r, ux + k * n, n)
            if T_fixed is None:
                rows.append(r)
                cols.append(np.full(self.nd, self.nw - 1))
        self.rows, self.cols = np.concatenate(rows), np.concatenate(cols)
        self.order = np.lexsort((self.rows, self.cols))  # column-major nonzero order
        ca, _ = casadi_modules()
        colind = np.concatenate([[0], np.cumsum(np.bincount(self.cols, minlength=self.nw))])
        self.sparsity = ca.Sparsity(self.ng, self.nw, colind.tolist(), self.rows[self.order].tolist())

    def split(self, w):
        nx, n, K = self.nx, self.n, self.K
        X = w[: nx * (K + 1)].reshape((K + 1, nx))
        U = w[nx * (K + 1): nx * (K + 1) + n * K].reshape((K, n))
        T = self.T_fixed if self.T_fixed is not None else float(w[-1])
        return X, U, T

    def _phi(self, x, u, h, sens, substeps=None):
        return self.arm.rollout(x, u[None, :], h, "rk4", self.m if substeps is None else substeps, sens, False)

    def _dphi_dh(self, x, u, h, substeps=None):
        e = 1e-6 * h
        plus = self._phi(x, u, h + e, False, substeps)[-1]
        minus = self._phi(x, u, h - e, False, substeps)[-1]
        return (plus - minus) / (2 * e)

    def _interval(self, x, u, h):
        """(Φ, A, B, c = ∂Φ/∂h or None, check states (C−1, nx), their A, B, c) through C pieces."""
        C, s = self.C, self.m // self.C
        if C == 1:
            states, A, B = self._phi(x, u, h, True)
            c = self._dphi_dh(x, u, h) if self.T_fixed is None else None
            return states[-1], A, B, c, [], [], [], []
        A, B = np.eye(self.nx), np.zeros((self.nx, self.n))
        c = np.zeros(self.nx)
        xs, As, Bs, cs = [], [], [], []
        for j in range(C):
            states, Ap, Bp = self._phi(x, u, h / C, True, s)
            A, B = Ap @ A, Ap @ B + Bp
            if self.T_fixed is None:
                c = Ap @ c + self._dphi_dh(x, u, h / C, s) / C
            x = states[-1]
            if j < C - 1:
                xs.append(x)
                As.append(A)
                Bs.append(B)
                cs.append(c)
        return x, A, B, (c if self.T_fixed is None else None), xs, As, Bs, cs

    def evaluate(self, w):
        """(outputs (ng,), Jacobian nonzeros in the order of self.rows/self.cols)."""
        w = np.asarray(w, dtype=float).ravel()
        if self._cache_w is not None and np.array_equal(w, self._cache_w):
            return self._cache
        X, U, T = self.split(w)
        h = T / self.K
        d, vals = np.empty(self.ng), []
        nx, N = self.nx, self.N
        checks = []
        for k in range(self.K):
            xe, A, B, c, xs, As, Bs, cs = self._interval(X[k], U[k], h)
            d[k * nx:(k + 1) * nx] = xe - X[k + 1]
            vals += [A.ravel(), B.ravel(), -np.ones(nx)]
            if c is not None:
                vals.append(c / self.K)
            checks.append((xs, As, Bs, cs))
        if self.nd:
            Q = np.array([x[:N] for xs, _, _, _ in checks for x in xs]).T  # (N, K (C−1))
            wv, dw = self._defl_map(Q)
            wv, dw = np.asarray(wv), np.asarray(dw).reshape(self.n, -1, N)  # dw[:, p, :]
            d[nx * self.K:] = wv.T.ravel()
            p = 0
            for k, (xs, As, Bs, cs) in enumerate(checks):
                G = dw[:, p:p + len(xs), :].transpose(1, 0, 2)  # (C−1, n, N)
                GA = np.concatenate([G[j] @ As[j][:N] for j in range(len(xs))])
                GB = np.concatenate([G[j] @ Bs[j][:N] for j in range(len(xs))])
                vals += [GA.ravel(), GB.ravel()]
                if self.T_fixed is None:
                    vals.append(np.concatenate([G[j] @ cs[j][:N] for j in range(len(xs))]) / self.K)
                p += len(xs)
        self._cache_w, self._cache = w.copy(), (d, np.concatenate(vals))
        return self._cache

    def function(self):
        """A casadi.Function w → defects with the sparse exact Jacobian (for nlpsol on MX)."""
        ca, _ = casadi_modules()
        return _Defects("flexarm_shooting", self)


def _callbacks():
    ca, _ = casadi_modules()

    class Jac(ca.Callback):
        def __init__(self, name, shoot, opts=None):
            ca.Callback.__init__(self)
            self.s = shoot
            self.construct(name, opts or {})

        def get_n_in(self):
            return 2

        def get_n_out(self):
            return 1

        def get_sparsity_in(self, i):
            return ca.Sparsity.dense(self.s.nw if i == 0 else self.s.ng, 1)

        def get_sparsity_out(self, i):
            return self.s.sparsity

        def eval(self, arg):
            _, vals = self.s.evaluate(np.asarray(arg[0]).ravel())
            return [ca.DM(self.s.sparsity, vals[self.s.order])]

    class Defects(ca.Callback):
        def __init__(self, name, shoot, opts=None):
            ca.Callback.__init__(self)
            self.s = shoot
            self.construct(name, opts or {})

        def get_n_in(self):
            return 1

        def get_n_out(self):
            return 1

        def get_sparsity_in(self, i):
            return ca.Sparsity.dense(self.s.nw, 1)

        def get_sparsity_out(self, i):
            return ca.Sparsity.dense(self.s.ng, 1)

        def eval(self, arg):
            d, _ = self.s.evaluate(np.asarray(arg[0]).ravel())
            return [ca.DM(d)]

        def has_jacobian(self):
            return True

        def get_jacobian(self, name, inames, onames, opts):
            self.jac = Jac(name, self.s, opts)  # the callback must outlive the solver: keep it
            return self.jac

    return Defects


def _Defects(name, shoot):
    return _callbacks()(name, shoot)
