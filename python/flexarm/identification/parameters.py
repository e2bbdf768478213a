"""The physical parameters π the equations of motion are linear in (docs/theory.md §17).

For a fixed mode basis, M q̈ + h + K q + D q̇ + G = Y(q, q̇, q̈) π with π, per link, the scales of
ρ and EI (1 for the arm as built) and the modal damping coefficients c = 2ζω [1/s], per hub its
mass, rotary inertia and viscous friction, then the payload's mass and rotary inertia, then per
elastic joint (docs/theory.md §21) its stiffness k, damping d, reflected rotor inertia J_m r² and
motor friction b_m (the gear ratio r is known). The names are those of ``Arm.parameter_names()``,
e.g. ``links[0].rigidity_scale``, ``links[1].modal_damping[0]``, ``hubs[1].inertia``, ``payload.mass``,
``joints[1].stiffness``.

This module adds, on top of the core's ``Arm.regressor`` and ``Arm.energy_regressor``:
stacked regressors over many samples, the identically-zero columns, the base parameters (the
combinations that stacked regressors can separate) and the arm rebuilt with other physical
values (modes recomputed: a new basis).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

__all__ = [
    "parameter_names", "stacked_regressor", "zero_columns", "BaseParameters", "base_parameters",
    "arm_with_parameters", "check_parameter_names", "damping_ratios",
]

_NAME = re.compile(
    r"^(?:(links)\[(\d+)\]\.(density_scale|rigidity_scale|modal_damping\[(\d+)\])"
    r"|hubs\[(\d+)\]\.(mass|inertia|friction)|payload\.(mass|inertia)"
    r"|joints\[(\d+)\]\.(stiffness|damping|reflected_inertia|motor_friction))$")


def parameter_names(arm) -> list[str]:
    """Names of the entries of ``arm.parameters()`` (docs/theory.md §17)."""
    return list(arm.parameter_names())


def check_parameter_names(arm, names) -> list[int]:
    """Indices in π of `names`; ValueError naming every unknown name and listing the valid ones."""
    if isinstance(names, str):
        names = [names]
    known = parameter_names(arm)
    index = {k: i for i, k in enumerate(known)}
    unknown = [str(k) for k in names if k not in index]
    if unknown:
        raise ValueError(f"unknown parameter name(s) {', '.join(repr(u) for u in unknown)}: expected some of "
                         f"{', '.join(known)}")
    dup = sorted({k for k in names if list(names).count(k) > 1})
    if dup:
        raise ValueError(f"parameter name(s) {', '.join(repr(d) for d in dup)} given more than once")
    if len(names) == 0:
        raise ValueError("params is empty: expected at least one parameter name")
    return [index[k] for k in names]


def _state_array(x, name: str, N: int) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != N:
        raise ValueError(f"{name} has shape {np.shape(x)}: expected (K, {N}) (one row of generalised coordinates "
                         "per sample)")
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise ValueError(f"{name} has a non-finite value at sample {bad[0]}, coordinate {bad[1]}")
    return a


def stacked_regressor(arm, q, qd, qdd) -> np.ndarray:
    """Y of every sample stacked: q, qd, qdd (K, N) → (K·N, P), rows sample by sample."""
    N = arm.dof
    Q, QD, QDD = (_state_array(x, nm, N) for x, nm in ((q, "q"), (qd, "qd"), (qdd, "qdd")))
    if not (len(Q) == len(QD) == len(QDD)):
        raise ValueError(f"q, qd, qdd have {len(Q)}, {len(QD)}, {len(QDD)} samples: expected the same number")
    return np.vstack([arm.regressor(a, b, c)[0] for a, b, c in zip(Q, QD, QDD)])


def zero_columns(arm, samples: int = 3, seed: int = 0) -> list[str]:
    """Names of the columns of Y that are identically zero (e.g. hub 0's mass, which never moves).

    Y's columns are the equations evaluated with one unit parameter and all others zero, so a
    parameter that never enters gives exact zeros: tested at a few random states.
    """
    rng = np.random.default_rng(seed)
    N = arm.dof
    Y = stacked_regressor(arm, rng.standard_normal((samples, N)) * 0.3, rng.standard_normal((samples, N)),
                          rng.standard_normal((samples, N)))
    names = parameter_names(arm)
    return [names[k] for k in range(Y.shape[1]) if not np.any(Y[:, k])]


@dataclass
class BaseParameters:
    """Identifiable combinations of π for a set of stacked regressors (docs/theory.md §17).

    names: one per base parameter, saying what it combines, e.g.
    ``hubs[0].inertia + 0.25*links[0].density_scale``; independent: indices in π of the
    parameters kept (pivots of the QR); combination: (r, P) matrix with π_base = combination @ π;
    Y_base = Y[:, independent] reproduces Y π as Y_base @ π_base; unidentifiable: names of the
    parameters whose columns are zero (they cannot be seen at all); rank: r.
    """

    names: list[str]
    independent: list[int]
    combination: np.ndarray
    unidentifiable: list[str]
    rank: int


def _format_combination(names, pivot: int, coeffs: np.ndarray, dependent: list[int]) -> str:
    terms = [names[pivot]]
    for c, k in zip(coeffs, dependent):
        if abs(c) > 1e-10:
            terms.append(f"{'+' if c > 0 else '-'} {abs(c):.6g}*{names[k]}")
    return " ".join(terms)


def base_parameters(Y: np.ndarray, names, tol: float = 1e-9) -> BaseParameters:
    """Base parameters of stacked regressors Y (rows: equations, columns: π) by rank-revealing QR.

    Column-pivoted QR (scipy.linalg.qr, pivoting=True) of Y with unit-norm columns ranks them;
    the first r pivots (r: diagonal of R above tol times the largest) are independent, and each
    dependent column is a combination of them: Y_dep = Y_ind β, so Y π = Y_ind (π_ind + β π_dep).
    Each base parameter is named by the combination it stands for.
    """
    import scipy.linalg

    Y = np.asarray(Y, dtype=float)
    names = list(names)
    if Y.ndim != 2 or Y.shape[1] != len(names):
        raise ValueError(f"Y has shape {Y.shape}: expected (rows, {len(names)}), one column per name")
    norms = np.linalg.norm(Y, axis=0)
    zero = [k for k in range(len(names)) if norms[k] == 0.0 or norms[k] < tol * max(norms.max(), 1e-300)]
    live = [k for k in range(len(names)) if k not in zero]
    Ys = Y[:, live] / norms[live]
    _, R, piv = scipy.linalg.qr(Ys, mode="economic", pivoting=True)
    d = np.abs(np.diag(R))
    r = int(np.sum(d > tol * d[0])) if d.size else 0
    ind = [live[p] for p in piv[:r]]
    dep = [live[p] for p in piv[r:]]
    # β from the triangular factor: R11 β_s = R12 (scaled columns), then undo the scaling.
    beta_s = scipy.linalg.solve_triangular(R[:r, :r], R[:r, r:]) if dep else np.zeros((r, 0))
    beta = beta_s * norms[dep][None, :] / norms[ind][:, None]
    comb = np.zeros((r, len(names)))
    out_names = []
    for a, k in enumerate(ind):
        comb[a, k] = 1.0
        comb[a, dep] = beta[a]
        out_names.append(_format_combination(names, k, beta[a], dep))
    return BaseParameters(out_names, ind, comb, [names[k] for k in zero], r)


def damping_ratios(arm) -> dict[str, float]:
    """ζ of every modal damping coefficient of π: {"links[i].modal_damping[j]": c/(2ω)}."""
    out = {}
    pi = dict(zip(parameter_names(arm), arm.parameters()))
    for i in range(arm.n_links):
        om = np.asarray(arm.modes(i).omega)
        for j in range(len(om)):
            out[f"links[{i}].modal_damping[{j}]"] = pi[f"links[{i}].modal_damping[{j}]"] / (2 * om[j])
    return out


def _parse(name: str):
    m = _NAME.match(name)
    if m is None:
        raise ValueError(f"unknown parameter name {name!r}")
    return m


def _joint_dict(j) -> dict:
    return dict(stiffness=j.stiffness, damping=j.damping, rotor_inertia=j.rotor_inertia, gear_ratio=j.gear_ratio,
                motor_friction=j.motor_friction, rotor=j.rotor)


def _make_joint(d: dict):
    from .._core import ElasticJoint

    return ElasticJoint(**d)


def _set_joint_value(joints: dict, name: str, i: int, what: str, v: float) -> None:
    """One ``joints[i].*`` entry of π into the joint dicts (the rotor inertia from J_m r², r known)."""
    if i not in joints:
        raise ValueError(f"{name}: joint {i} is not elastic (elastic joints: {sorted(joints)})")
    positive = what in ("stiffness", "reflected_inertia")
    if (positive and v <= 0) or v < 0:
        raise ValueError(f"{name} = {v:g} is invalid: expected a value {'> 0' if positive else '>= 0'}")
    if what == "reflected_inertia":
        joints[i]["rotor_inertia"] = v / joints[i]["gear_ratio"] ** 2
    else:
        joints[i][what] = v


def arm_with_parameters(arm, values: dict[str, float]):
    """The arm with some physical parameters changed, modes recomputed (a new basis).

    values: {name: value} in the units of π relative to `arm`: a ``density_scale`` or
    ``rigidity_scale`` multiplies the link's ρ or EI, ``modal_damping[j]`` is c = 2ζω [1/s] (the
    new arm's ζ_j is c/(2ω_j) with its own ω_j), hub and payload values are absolute. Tip-body
    overrides of the links are kept; default tip bodies follow the new masses. Returns a new
    :class:`flexarm.Arm` (whose own π has scales 1). Elastic joints are kept; a
    ``joints[i].*`` value is absolute, ``joints[i].reflected_inertia`` = J_m r² sets the rotor
    inertia J_m with the joint's known gear ratio r.
    """
    from .._core import Hub, Link, Payload
    from ..arm import Arm

    links = list(arm.links)
    hubs = [dict(mass=h.mass, inertia=h.inertia, friction=h.friction, torque_limit=h.torque_limit)
            for h in arm.hubs]
    joints = {i: _joint_dict(h.joint) for i, h in enumerate(arm.hubs) if h.joint is not None}
    payload = dict(mass=arm.payload.mass, inertia=arm.payload.inertia)
    rho = [l.mass_per_length for l in links]
    EI = [l.flexural_rigidity for l in links]
    pi = dict(zip(parameter_names(arm), arm.parameters()))
    c = {i: [pi[f"links[{i}].modal_damping[{j}]"] for j in range(l.modes)] for i, l in enumerate(links)}
    for name, v in values.items():
        m = _parse(name)
        v = float(v)
        if not np.isfinite(v):
            raise ValueError(f"{name} = {v} is invalid: expected a finite number")
        if m.group(1):
            i = int(m.group(2))
            if i >= len(links):
                raise ValueError(f"{name}: the arm has {len(links)} links")
            what = m.group(3)
            if what == "density_scale":
                if v <= 0:
                    raise ValueError(f"{name} = {v:g} is invalid: expected a scale > 0")
                rho[i] = links[i].mass_per_length * v
            elif what == "rigidity_scale":
                if v <= 0:
                    raise ValueError(f"{name} = {v:g} is invalid: expected a scale > 0")
                EI[i] = links[i].flexural_rigidity * v
            else:
                j = int(m.group(4))
                if j >= links[i].modes:
                    raise ValueError(f"{name}: link {i} has {links[i].modes} modes")
                if v < 0:
                    raise ValueError(f"{name} = {v:g} is invalid: expected a damping coefficient >= 0")
                c[i][j] = v
        elif m.group(8):
            _set_joint_value(joints, name, int(m.group(8)), m.group(9), v)
        elif m.group(5):
            i = int(m.group(5))
            if v < 0:
                raise ValueError(f"{name} = {v:g} is invalid: expected a value >= 0")
            hubs[i][m.group(6)] = v
        else:
            if v < 0:
                raise ValueError(f"{name} = {v:g} is invalid: expected a value >= 0")
            payload[m.group(7)] = v

    def build(zetas):
        new_links = [Link(l.length, rho[i], EI[i], l.modes, zetas[i], l.tip_mass, l.tip_inertia)
                     for i, l in enumerate(links)]
        new_hubs = [Hub(**h, joint=_make_joint(joints[i]) if i in joints else None) for i, h in enumerate(hubs)]
        return Arm(new_links, new_hubs, Payload(**payload), tuple(arm.gravity), geometry=arm.geometry)

    undamped = build([0.0] * len(links))
    zetas = []
    for i, l in enumerate(links):
        om = np.asarray(undamped.modes(i).omega)
        zetas.append([c[i][j] / (2 * om[j]) for j in range(l.modes)] if l.modes else 0.0)
    return build(zetas)
