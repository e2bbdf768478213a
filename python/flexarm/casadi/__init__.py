"""The arm as CasADi functions (docs/casadi.md).

Each function returns a :class:`casadi.Function` whose body is an SX
expression graph replayed from the operation tape that the C++ core records
from its own templated equations (the recursive pass of
``arm.forward_dynamics``), so CasADi's AD, ``nlpsol``/``Opti``,
``Function.generate`` and acados work on the same model as the rest of
flexarm. x = (q, q̇) (2N), u = the joint torques τ (n).

    dynamics(arm)            f(x, u) → ẋ
    implicit_dynamics(arm)   (x, ẋ, u) → (ẋ_q − q̇, M q̈ + h + K q + D q̇ + G − Bτ)
    inverse_dynamics(arm)    (q, q̇, q̈) → M q̈ + h + K q + D q̇ + G
    mass_matrix(arm)         q → M
    kinematics(arm)          q → (end effector (2), tip deflections (n))
    point(arm, link, x)      q → position of the point at distance x along `link`
    energy(arm)              (q, q̇) → (kinetic, potential)
    rk4_step(arm, dt, substeps=1)  (x, u) → x⁺, the map of arm.step(x, u, dt) (substeps times dt/substeps)

``params=[...]`` adds an input p of named physical parameters (gravity and
the arm's parameters π, see :func:`parameter_names`); at p =
:func:`nominal_parameters` the function is the arm, away from it the
fixed-basis model (the nominal mode shapes, docs/casadi.md).
"""

from __future__ import annotations

try:
    import casadi as ca
except ImportError as exc:  # pragma: no cover - exercised in a subprocess by the tests
    raise ImportError(
        "flexarm.casadi needs CasADi, an optional dependency: pip install 'flexarm[casadi]'"
    ) from exc

import numbers

import numpy as np

from .. import _core
from . import _tape
from .._checks import finite_number, positive_number, whole_number

__all__ = [
    "dynamics",
    "implicit_dynamics",
    "inverse_dynamics",
    "mass_matrix",
    "kinematics",
    "point",
    "energy",
    "rk4_step",
    "parameter_names",
    "nominal_parameters",
]


def _check_arm(arm) -> None:
    if not isinstance(arm, _core.Arm):
        raise ValueError(f"arm = {type(arm).__name__} is invalid: expected a flexarm.Arm")


def _names(arm, params):
    _check_arm(arm)
    return None if params is None else _tape.expand_names(arm, params)


def parameter_names(arm) -> list[str]:
    """Every name `params` accepts for this arm ('gravity' stands for both components)."""
    _check_arm(arm)
    return list(_tape.parameter_slots(arm))


def nominal_parameters(arm, params) -> np.ndarray:
    """The arm's own value of each parameter of `params`, in order (p at which f is the arm)."""
    return _tape.nominal(arm, _names(arm, params))


def _build(arm, what, state_syms, state_names, out_names, out_split, params, name, link=0, x=0.0):
    """A casadi.Function from the tape of `what`: state inputs, optional p, outputs split by sizes."""
    names = _names(arm, params)
    with_p = names is not None
    tape = _tape.record(arm, what, with_p, link, x)
    inputs = [s for sym in state_syms for s in _tape.scalars(sym)]
    syms, sym_names = list(state_syms), list(state_names)
    if with_p:
        p = ca.SX.sym("p", len(names))
        inputs += _tape.parameter_block(arm, names, p)
        syms.append(p)
        sym_names.append("p")
    out = _tape.replay(tape, inputs)
    outputs, k = [], 0
    for size in out_split:
        if isinstance(size, tuple):
            rows, cols = size
            flat = out[k : k + rows * cols]
            outputs.append(ca.reshape(_tape.column(flat), cols, rows).T)  # row-major tape
            k += rows * cols
        else:
            outputs.append(_tape.column(out[k : k + size]))
            k += size
    return ca.Function(name, syms, outputs, sym_names, out_names)


def dynamics(arm, params=None) -> ca.Function:
    """f(x, u[, p]) → ẋ = (q̇, q̈): the forward dynamics of arm.forward_dynamics.

    q̈ = M⁻¹(Bτ − h − K q − D q̇ − G) with M from the templated composite-inertia
    routine and an unrolled Cholesky solve in the graph (no inverse, no SX solve).
    """
    _check_arm(arm)
    N, n = arm.dof, arm.n_links
    x, u = ca.SX.sym("x", 2 * N), ca.SX.sym("u", n)
    names = _names(arm, params)
    tape = _tape.record(arm, "forward_dynamics", names is not None)
    inputs = _tape.scalars(x) + _tape.scalars(u)
    syms, sym_names = [x, u], ["x", "u"]
    if names is not None:
        p = ca.SX.sym("p", len(names))
        inputs += _tape.parameter_block(arm, names, p)
        syms.append(p)
        sym_names.append("p")
    qdd = _tape.column(_tape.replay(tape, inputs))
    return ca.Function("flexarm_dynamics", syms, [ca.vertcat(x[N:], qdd)], sym_names, ["xdot"])


def implicit_dynamics(arm, params=None) -> ca.Function:
    """(x, ẋ, u[, p]) → residual (2N): (ẋ_q − q̇, M ẋ_q̇ + h + K q + D q̇ + G − Bτ), no M⁻¹.

    Zero exactly when ẋ = f(x, u): acados' f_impl_expr.
    """
    _check_arm(arm)
    N, n = arm.dof, arm.n_links
    x, xdot, u = ca.SX.sym("x", 2 * N), ca.SX.sym("xdot", 2 * N), ca.SX.sym("u", n)
    return _build(arm, "implicit_dynamics", [x, xdot, u], ["x", "xdot", "u"], ["residual"], [2 * N], params,
                  "flexarm_implicit_dynamics")


def inverse_dynamics(arm, params=None) -> ca.Function:
    """(q, q̇, q̈[, p]) → M q̈ + h + K q + D q̇ + G (N): the generalised force of arm.inverse_dynamics."""
    _check_arm(arm)
    N = arm.dof
    q, qd, qdd = ca.SX.sym("q", N), ca.SX.sym("qd", N), ca.SX.sym("qdd", N)
    return _build(arm, "inverse_dynamics", [q, qd, qdd], ["q", "qd", "qdd"], ["force"], [N], params,
                  "flexarm_inverse_dynamics")


def mass_matrix(arm, params=None) -> ca.Function:
    """q[, p] → M(q) (N × N), symmetric."""
    _check_arm(arm)
    N = arm.dof
    q = ca.SX.sym("q", N)
    return _build(arm, "mass_matrix", [q], ["q"], ["M"], [(N, N)], params, "flexarm_mass_matrix")


def kinematics(arm) -> ca.Function:
    """q → (end effector p_n(l_n) (2), tip deflection w_i(l_i) of every link (n))."""
    _check_arm(arm)
    q = ca.SX.sym("q", arm.dof)
    return _build(arm, "kinematics", [q], ["q"], ["end_effector", "tip_deflection"], [2, arm.n_links], None,
                  "flexarm_kinematics")


def point(arm, link: int, x: float) -> ca.Function:
    """q → world position (2) of the material point at distance x [m] from the joint of `link` (0-based)."""
    _check_arm(arm)
    if isinstance(link, bool) or not isinstance(link, numbers.Integral) or not 0 <= link < arm.n_links:
        raise ValueError(f"link = {link!r} is invalid: expected a link index from 0 to {arm.n_links - 1}")
    finite_number("x", x, expected=f"a distance along link {link} [m]")
    q = ca.SX.sym("q", arm.dof)
    return _build(arm, "point", [q], ["q"], ["position"], [2], None, "flexarm_point", int(link), float(x))


def energy(arm, params=None) -> ca.Function:
    """(q, q̇[, p]) → (kinetic, potential) [J], as arm.energy (potential: elastic + gravity)."""
    _check_arm(arm)
    N = arm.dof
    q, qd = ca.SX.sym("q", N), ca.SX.sym("qd", N)
    return _build(arm, "energy", [q, qd], ["q", "qd"], ["kinetic", "potential"], [1, 1], params,
                  "flexarm_energy")


def rk4_step(arm, dt: float, substeps: int = 1, params=None, check_stability: bool = True) -> ca.Function:
    """(x, u[, p]) → x⁺: `substeps` classical RK4 steps of dt/substeps with u held, the map of
    ``arm.step(x, u, dt / substeps)`` applied `substeps` times; f composed inside CasADi.

    check_stability: ValueError when dt/substeps exceeds RK4's stable step for the arm's highest
    frequency (as arm.step does).
    """
    _check_arm(arm)
    positive_number("dt", dt, "a positive finite step [s]")
    whole_number("substeps", substeps)
    h = float(dt) / int(substeps)
    if check_stability:
        N, n = arm.dof, arm.n_links
        try:
            arm.step(np.zeros(2 * N), np.zeros(n), h, "rk4", True)
        except ValueError as exc:
            raise ValueError(
                f"dt = {dt!r} with substeps = {substeps} is invalid: {exc} "
                "(raise substeps, or pass check_stability=False)"
            ) from None
    f = dynamics(arm, params)
    N, n = arm.dof, arm.n_links
    x, u = ca.SX.sym("x", 2 * N), ca.SX.sym("u", n)
    extra = [ca.SX.sym("p", f.size1_in(2))] if params is not None else []
    xs = x
    for _ in range(int(substeps)):
        # arm.step: k1 = f(x), k2 = f(x + h/2 k1), k3 = f(x + h/2 k2), k4 = f(x + h k3).
        k1 = f(xs, u, *extra)
        k2 = f(xs + (0.5 * h) * k1, u, *extra)
        k3 = f(xs + (0.5 * h) * k2, u, *extra)
        k4 = f(xs + h * k3, u, *extra)
        xs = xs + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    names = ["x", "u"] + (["p"] if extra else [])
    return ca.Function("flexarm_rk4_step", [x, u] + extra, [xs], names, ["x_next"])
