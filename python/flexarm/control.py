"""Vibration control from the model (docs/theory.md §9, §15): which modes to
shape, input-shaper design, LQR gains.

The shapers, the shaped profiles, the reference-tracking :class:`JointPD` and
the :class:`StateFeedback` law all run in C++ (``flexarm._core``); this module
only reads the linearised model (``arm.linearize``) and designs.

Which modes matter (:func:`vibration_modes`, used by :func:`design_shaper`):
the oscillatory eigenvalues λ = −ζω ± iω√(1−ζ²) of the linearisation about q
(x = (q, q̇), ``arm.linearize(q=q, tau=tau)``) —

* with ``controllers`` (a list of :class:`JointPD`, one per joint, or a
  :class:`StateFeedback`): of the closed loop A − B K, where a JointPD on
  joint j contributes K[j, j] = kp and K[j, N + j] = kd (its target and
  feed-forward do not change the linear dynamics about q); on an elastic joint
  (docs/theory.md §21) the PD reads the motor angle, column motor_index(j);
* without: of the free arm A (for an undamped arm without gravity these are
  ``arm.natural_frequencies(q, joints="free")``, the joint springs' modes
  included; the joints' rigid-body zero eigenvalues are dropped; link damping,
  hub friction and joint dampers give ζ).

:func:`design_shaper` shapes, by default, every *lightly damped* one of them
(ζ < ``max_damping``, default 0.2; optionally only those below
``max_frequency_hz``): one shaper per mode, convolved. ``modes=`` chooses
explicitly. Design at the configuration where the vibration matters (the end
of a rest-to-rest move): the frequencies depend on q. Under gravity, take the
linear model about an equilibrium, ``q, tau = static_equilibrium(arm, theta)``
(the links' static sag and the holding torques): a state that is not at rest
(the straight arm at zero torque falls) gets a :class:`NotAtRestWarning`.
"""

from __future__ import annotations

import numbers
from typing import Any, Sequence

import numpy as np
import pandas as pd

from . import _core

__all__ = ["vibration_modes", "design_shaper", "lqr", "joint_pd_gain", "default_pd_gains", "compare_moves", "plot_moves",
           "static_equilibrium", "NotAtRestWarning"]


class NotAtRestWarning(UserWarning):
    """The state a linear model is taken about is not at rest (q̈ ≠ 0 with q̇ = 0 and the given
    torque): under gravity the straight, undeflected arm at zero torque falls, and the modes,
    shapers and gains of its linearisation are those of a moving arm."""


def static_equilibrium(arm, theta) -> tuple[np.ndarray, np.ndarray]:
    """(q, tau): the arm held at the joint angles theta (n) at rest: the links' static deflection
    under gravity and the holding torques, so that ``arm.forward_dynamics(q, 0, tau) = 0``. It is
    the static start of :func:`flexarm.track` (a motion that stays at theta), so the linear models
    of :func:`vibration_modes`, :func:`design_shaper` and :func:`lqr` can be taken about it
    (``q=q, tau=tau``)."""
    th = np.asarray(theta, dtype=float)
    if th.shape != (arm.n_links,) or not np.all(np.isfinite(th)):
        raise ValueError(f"theta = {theta!r} is invalid: expected {arm.n_links} finite joint angles [rad]")
    from .tracking import track

    # a C⁴ hold of eight stable steps (an elastic joint's motor torque differentiates θ on the step grid)
    h = min(1e-3, 0.5 * _core.stable_step(arm))
    run = track(arm, _core.JointTrajectory.rest_to_rest(th, th, 8 * h, profile="nonic"), h, initial_modes="static")
    return np.asarray(run.q)[0].copy(), np.asarray(run.tau)[0].copy()


def _q(arm, q) -> np.ndarray:
    if q is None:
        return np.zeros(arm.dof)
    v = np.asarray(q, dtype=float)
    if v.ndim != 1 or v.shape[0] not in (arm.n_links, arm.dof) or not np.all(np.isfinite(v)):
        raise ValueError(f"q = {q!r} is invalid: expected {arm.n_links} joint angles or {arm.dof} finite "
                         "coordinates")
    if v.shape[0] == arm.n_links:  # joint angles only: undeflected links, unstretched joint springs
        full = np.zeros(arm.dof)
        full[:arm.n_links] = v
        for i in arm.elastic_joints:
            full[arm.motor_index(i)] = v[i]
        v = full
    return v


def _measured(arm, j: int) -> int:
    """The coordinate a JointPD on joint j measures: its motor angle q_m if the joint is elastic
    (docs/theory.md §21), else its joint angle θ_j."""
    m = arm.motor_index(j)
    return j if m < 0 else m


def _linearize(arm, q, tau):
    q_full = _q(arm, q)
    _warn_unless_at_rest(arm, q_full, tau)
    A, B = arm.linearize(q=q_full, tau=tau)
    return np.asarray(A, dtype=float), np.asarray(B, dtype=float)


def _warn_unless_at_rest(arm, q_full: np.ndarray, tau) -> None:
    """NotAtRestWarning when the arm at q_full, q̇ = 0 under tau accelerates."""
    u = np.zeros(arm.n_links) if tau is None else np.asarray(tau, dtype=float)
    try:
        qdd = np.asarray(arm.forward_dynamics(q_full, np.zeros(arm.dof), u), dtype=float)
    except (TypeError, ValueError):
        return  # bad input: arm.linearize names it
    g = float(np.hypot(*arm.gravity))
    shortest = min(arm.links[i].length for i in range(arm.n_links))
    if np.max(np.abs(qdd), initial=0.0) > 1e-6 * (1.0 + g / shortest):
        import warnings

        warnings.warn(NotAtRestWarning(
            f"the linear model is taken about a state that is not at rest: q̈ up to {np.max(np.abs(qdd)):.3g} there "
            f"({'under gravity ' if g > 0 else ''}with q̇ = 0 and the given torque), so its modes and gains are those of "
            "a moving arm; pass the equilibrium, q, tau = flexarm.control.static_equilibrium(arm, theta), as q=q, "
            "tau=tau"), stacklevel=4)


def joint_pd_gain(arm, controllers) -> np.ndarray:
    """The gain K (n, 2N) of u = −K x equivalent, about a configuration, to
    ``controllers``: a list with one entry per joint (a :class:`JointPD`
    contributes kp at (i, j) and kd at (i, N + j) for the joint j it reads; on an elastic
    joint it reads the motor angle, so j is ``arm.motor_index(j)``; any other
    entry, e.g. a profile, contributes nothing), or a :class:`StateFeedback`
    (its K)."""
    n, N = arm.n_links, arm.dof
    if isinstance(controllers, _core.StateFeedback):
        K = np.asarray(controllers.K, dtype=float)
        if K.shape != (n, 2 * N):
            raise ValueError(f"controllers.K has shape {K.shape}: expected (n_links, 2 dof) = ({n}, {2 * N})")
        return K
    if not isinstance(controllers, (list, tuple)) or len(controllers) != n:
        raise ValueError(f"controllers = {controllers!r} is invalid: expected a list with one entry per joint ({n}) "
                         "(JointPD for the controlled joints) or a StateFeedback")
    K = np.zeros((n, 2 * N))
    for i, c in enumerate(controllers):
        if isinstance(c, _core.JointPD):
            j = i if c.joint is None else int(c.joint)
            if not 0 <= j < n:
                raise ValueError(f"controllers[{i}].joint = {j} is invalid: expected 0 to {n - 1}")
            k = _measured(arm, j)
            K[i, k] += c.kp
            K[i, N + k] += c.kd
    return K


def vibration_modes(arm, controllers=None, q=None, tau=None) -> pd.DataFrame:
    """The oscillatory modes of the linearisation about q (see the module
    docstring): a table sorted by frequency with columns ``frequency_hz``
    (undamped natural frequency ω/2π [Hz]), ``damping_ratio`` ζ,
    ``damped_frequency_hz`` and ``eigenvalue`` (the one with positive
    imaginary part). ``controllers``: None (free arm), a list of JointPD (one
    entry per joint) or a StateFeedback. q: joint angles (n) or full
    coordinates (N); default the straight arm. tau: torque of the linearisation
    (default zero)."""
    A, B = _linearize(arm, q, tau)
    if controllers is not None:
        A = A - B @ joint_pd_gain(arm, controllers)
    lam = np.linalg.eigvals(A)
    scale = max(1.0, float(np.max(np.abs(lam)))) if lam.size else 1.0
    lam = lam[lam.imag > 1e-7 * scale]  # the joints' rigid-body (double) zero eigenvalues split by ~√eps
    w = np.abs(lam)
    order = np.argsort(w, kind="stable")
    lam, w = lam[order], w[order]
    zeta = np.clip(-lam.real / w, -1.0, 1.0) if w.size else w
    return pd.DataFrame({"frequency_hz": w / (2 * np.pi), "damping_ratio": zeta,
                         "damped_frequency_hz": lam.imag / (2 * np.pi), "eigenvalue": lam})


def design_shaper(arm, kind: str = "zvd", controllers=None, q=None, modes=None, max_damping: float = 0.2,
                  tolerance: float = 0.05, max_frequency_hz: float | None = None, tau=None) -> _core.InputShaper:
    """An input shaper for the modes of the arm that matter (docs/theory.md §9, §15).

    kind: "zv", "zvd", "zvdd" or "ei" (tolerance: EI's tolerable vibration).
    controllers: None (shape for the free arm's modes), a list of :class:`JointPD`
        (one entry per joint: the closed loop's modes) or a :class:`StateFeedback`.
    q: configuration of the linearisation (joint angles or full coordinates; default
        the straight arm). Use the end of the move.
    modes: None — every lightly damped mode (damping ratio < max_damping, and
        frequency <= max_frequency_hz when given) of :func:`vibration_modes`;
        or a list whose entries are ints (row indices into that table, sorted by
        frequency), floats (a frequency [Hz], undamped) or (frequency_hz,
        damping_ratio) pairs.
    Returns one shaper per chosen mode, convolved (:meth:`InputShaper.convolve`).
    Raises ValueError when no mode is chosen.
    """
    if not isinstance(kind, str):
        raise ValueError(f"kind = {kind!r} is invalid: expected one of 'zv', 'zvd', 'zvdd', 'ei'")
    if not (isinstance(max_damping, numbers.Real) and 0.0 < max_damping <= 1.0):
        raise ValueError(f"max_damping = {max_damping!r} is invalid: expected a damping ratio in (0, 1]")
    if max_frequency_hz is not None and not (isinstance(max_frequency_hz, numbers.Real) and max_frequency_hz > 0):
        raise ValueError(f"max_frequency_hz = {max_frequency_hz!r} is invalid: expected a frequency > 0 [Hz] or None")
    chosen: list[tuple[float, float]] = []
    table = None
    if modes is None:
        table = vibration_modes(arm, controllers, q, tau)
        for f, z in zip(table["frequency_hz"], table["damping_ratio"]):
            if z < max_damping and (max_frequency_hz is None or f <= max_frequency_hz):
                chosen.append((float(f), max(0.0, float(z))))
        if not chosen:
            raise ValueError(f"no lightly damped mode (damping ratio < max_damping = {max_damping:g}"
                             + (f", frequency <= {max_frequency_hz:g} Hz" if max_frequency_hz else "")
                             + ") at this configuration: pass modes=[...] explicitly or raise max_damping")
    else:
        if isinstance(modes, (numbers.Real, tuple)) and not isinstance(modes, bool):
            modes = [modes]
        if not isinstance(modes, (list, np.ndarray)) or len(modes) == 0:
            raise ValueError(f"modes = {modes!r} is invalid: expected a non-empty list of mode indices, "
                             "frequencies [Hz] or (frequency_hz, damping_ratio) pairs")
        for k, m in enumerate(modes):
            if isinstance(m, (numbers.Integral, np.integer)) and not isinstance(m, bool):
                if table is None:
                    table = vibration_modes(arm, controllers, q, tau)
                if not 0 <= int(m) < len(table):
                    raise ValueError(f"modes[{k}] = {m} is invalid: expected an index from 0 to {len(table) - 1} "
                                     "into flexarm.vibration_modes(arm, controllers, q)")
                chosen.append((float(table["frequency_hz"].iloc[int(m)]),
                               max(0.0, float(table["damping_ratio"].iloc[int(m)]))))
            elif isinstance(m, numbers.Real) and not isinstance(m, bool):
                chosen.append((float(m), 0.0))
            elif isinstance(m, (tuple, list)) and len(m) == 2:
                chosen.append((float(m[0]), float(m[1])))
            else:
                raise ValueError(f"modes[{k}] = {m!r} is invalid: expected a mode index (int), a frequency [Hz] "
                                 "(float) or a (frequency_hz, damping_ratio) pair")
    shaper = None
    for f, z in chosen:
        s = _core.InputShaper(kind, f, z, tolerance)
        shaper = s if shaper is None else shaper.convolve(s)
    return shaper


def _square(name: str, M, size: int) -> np.ndarray:
    a = np.asarray(M, dtype=float)
    if a.ndim == 0:
        a = np.full(size, float(a))
    if a.ndim == 1:
        if a.shape[0] != size:
            raise ValueError(f"{name} has {a.shape[0]} diagonal entries: expected {size}")
        a = np.diag(a)
    if a.shape != (size, size):
        raise ValueError(f"{name} has shape {a.shape}: expected ({size}, {size}) (or its {size} diagonal entries)")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} has non-finite entries")
    if not np.allclose(a, a.T, rtol=1e-10, atol=1e-12 * max(1.0, np.abs(a).max())):
        raise ValueError(f"{name} is not symmetric: expected a symmetric weight matrix")
    return 0.5 * (a + a.T)


def lqr(arm, Q, R, q=None, tau=None) -> np.ndarray:
    """LQR gain K (n_links, 2 dof) for x = (q − q0, q̇) of the linearisation about q
    (``arm.linearize``): minimises ∫ xᵀQx + uᵀRu dt with u = −K x, from the
    continuous algebraic Riccati equation (scipy.linalg.solve_continuous_are).

    Q: (2N, 2N) symmetric positive semi-definite, or its 2N diagonal entries.
    R: (n, n) symmetric positive definite, its n diagonal entries, or a number.
    q: joint angles (n) or coordinates (N) of the linearisation (default the
    straight arm); tau: its torque (default zero). Use with
    ``StateFeedback(K, reference=x_target)``.
    """
    from scipy import linalg

    N, n = arm.dof, arm.n_links
    Qm = _square("Q", Q, 2 * N)
    Rm = _square("R", R, n)
    if np.linalg.eigvalsh(Qm).min() < -1e-10 * max(1.0, np.abs(Qm).max()):
        raise ValueError("Q is not positive semi-definite: expected state weights >= 0")
    if np.linalg.eigvalsh(Rm).min() <= 0.0:
        raise ValueError("R is not positive definite: expected torque weights > 0")
    A, B = _linearize(arm, q, tau)
    try:
        P = linalg.solve_continuous_are(A, B, Qm, Rm)
    except (np.linalg.LinAlgError, ValueError) as err:
        raise ValueError(f"lqr: the Riccati equation has no stabilising solution ({err}); weight every mode in Q "
                         "(e.g. a positive diagonal) so that the system is detectable") from None
    K = np.linalg.solve(Rm, B.T @ P)
    if not np.all(np.isfinite(K)):
        raise ValueError("lqr: the Riccati solution is not finite; check the weights Q and R")
    return K


def default_pd_gains(arm, q=None, fraction: float = 0.25, damping_ratio: float = 0.7):
    """Joint PD gains with a bandwidth well below the first flexible mode: for joint i,
    kp_i = M_ii (2π f_c)², kd_i = 2 ζ M_ii (2π f_c), f_c = fraction × the lowest
    free-arm natural frequency at q, M_ii the diagonal of the mass matrix at q
    (each joint as if alone; for an elastic joint, whose PD reads the motor, M_ii plus the
    reflected rotor inertia: link and motor move together below the joint's resonance).
    Returns (kp, kd), each (n,)."""
    qv = _q(arm, q)
    freqs = np.asarray(arm.natural_frequencies(qv, joints="free"))
    if freqs.size == 0:
        raise ValueError("the arm has no flexible link and no elastic joint: default_pd_gains sets the bandwidth "
                         "below the lowest flexible mode, and there is none; give kp and kd")
    f1 = float(np.min(freqs))
    w = 2 * np.pi * fraction * f1
    diag = np.diag(np.asarray(arm.mass_matrix(qv)))
    m = diag[:arm.n_links].copy()
    for i in arm.elastic_joints:
        m[i] += diag[arm.motor_index(i)]
    return m * w**2, 2 * damping_ratio * m * w


def compare_moves(arm, move, kind: str = "zvd", kp=None, kd=None, with_lqr: bool = False,
                  duration: float = 20.0, settle_band: float = 0.02, residual_window: float | None = None,
                  lqr_weights=(10.0, 1000.0, 0.0), dt: float | None = None):
    """Rest-to-rest move from the straight arm to joint angles ``move`` (n), three ways:

    * "step": a joint PD per joint (kp, kd; default :func:`default_pd_gains`) with a
      step reference;
    * "<kind>": the same PD with the step reference shaped by
      ``design_shaper(arm, kind, controllers, q=move)``;
    * "lqr" (with_lqr): ``StateFeedback(lqr(arm, Q, I, q=move), reference=(move, 0))``,
      Q = diag(lqr_weights[0] on the joint angles, [1] on the modal coordinates,
      [2] on all rates).

    Each runs for ``duration`` [s] with RK4 at half the arm's stable step (smaller if
    the closed loop needs it). Returns (table, trajectories, shaper): the table has per
    case the move time [s] (after which every joint stays within settle_band × |Δθ_max|
    of its target), the peak |torque| per joint [N m], the peak and the residual
    (over the last residual_window s, default a quarter of the duration) |tip
    deflection| per link [mm].
    """
    from .simulation import simulate

    n, N = arm.n_links, arm.dof
    target = np.asarray(move, dtype=float)
    if target.shape != (n,) or not np.all(np.isfinite(target)):
        raise ValueError(f"move = {move!r} is invalid: expected {n} finite joint angles [rad]")
    if not np.any(target != 0.0):
        raise ValueError("move is all zeros: expected a move away from the straight arm")
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"duration = {duration!r} is invalid: expected a positive time [s]")
    if not (0 < settle_band < 1):
        raise ValueError(f"settle_band = {settle_band!r} is invalid: expected a fraction in (0, 1)")
    if not any(arm.mode_count(i) for i in range(n)) and not arm.n_elastic:
        raise ValueError("the arm's links are all rigid and its joints too: a rest-to-rest move of a rigid arm "
                         "leaves no vibration to shape; give at least one link modes > 0")
    gains = default_pd_gains(arm, target) if kp is None or kd is None else (None, None)
    kp = gains[0] if kp is None else np.broadcast_to(np.asarray(kp, dtype=float), (n,))
    kd = gains[1] if kd is None else np.broadcast_to(np.asarray(kd, dtype=float), (n,))
    window = duration / 4 if residual_window is None else float(residual_window)
    if not 0 < window <= duration:
        raise ValueError(f"residual_window = {residual_window!r} is invalid: expected 0 < window <= duration")
    controllers = [_core.JointPD(float(kp[i]), float(kd[i])) for i in range(n)]
    shaper = design_shaper(arm, kind, controllers, q=target)
    A, B = _linearize(arm, target, None)

    def step_for(K):
        lam = np.abs(np.linalg.eigvals(A - B @ K)).max()
        limit = 0.5 * _core.stable_step(arm)
        return min(limit, 1.5 / lam) if dt is None else float(dt)

    K_pd = joint_pd_gain(arm, controllers)
    cases = {"step": [_core.JointPD(float(kp[i]), float(kd[i]), target=_core.Step(float(target[i])))
                      for i in range(n)],
             kind: [_core.JointPD(float(kp[i]), float(kd[i]), target=shaper.shape(_core.Step(float(target[i]))))
                    for i in range(n)]}
    steps = {"step": step_for(K_pd), kind: step_for(K_pd)}
    if with_lqr:
        qh, qf, qr = lqr_weights
        weights = np.array([qh] * n + [qf] * (N - n) + [qr] * N)
        x_ref = np.zeros(2 * N)
        x_ref[:n] = target
        for i in arm.elastic_joints:  # motor angles weighted and targeted like the joint angles
            weights[arm.motor_index(i)] = qh
            x_ref[arm.motor_index(i)] = target[i]
        K = lqr(arm, np.diag(weights), np.eye(n), q=target)
        cases["lqr"] = _core.StateFeedback(K, reference=x_ref)
        steps["lqr"] = step_for(K)
    trajectories, rows = {}, []
    for name, torques in cases.items():
        tr = simulate(arm, torques, duration, steps[name])
        trajectories[name] = tr
        err = np.abs(tr.hub_angles - target[None, :])
        outside = np.nonzero(np.any(err > settle_band * np.abs(target).max(), axis=1))[0]
        move_time = 0.0 if outside.size == 0 else float(tr.t[min(outside[-1] + 1, len(tr.t) - 1)])
        if outside.size and outside[-1] == len(tr.t) - 1:
            move_time = float("nan")  # not settled within the duration
        late = tr.t >= duration - window
        row = {"case": name, "move time [s]": move_time}
        for i in range(n):
            row[f"peak |tau[{i}]| [N m]"] = float(np.abs(tr.tau[:, i]).max())
        for i in range(n):
            row[f"peak |tip[{i}]| [mm]"] = 1e3 * float(np.abs(tr.tip_deflections[:, i]).max())
        for i in range(n):
            row[f"residual |tip[{i}]| [mm]"] = 1e3 * float(np.abs(tr.tip_deflections[late, i]).max())
        for c, i in enumerate(tr.elastic_joints):  # elastic joints only
            row[f"residual |torsion[{i}]| [N m]"] = float(np.abs(tr.joint_torsions[late, c]).max())
        rows.append(row)
    return pd.DataFrame(rows), trajectories, shaper


def plot_moves(trajectories: dict, move=None, path=None):
    """Hub angles and tip deflections of the cases of :func:`compare_moves`."""
    from .plots import _figure, save_figure

    fig, ax = _figure(2, 1, size=(7.5, 6.0), sharex=True)
    for k, (name, tr) in enumerate(trajectories.items()):
        for i in range(tr.n_links):
            ls = ["-", "--", ":", "-."][i % 4]
            ax[0, 0].plot(tr.t, np.degrees(tr.hub_angles[:, i]), color=f"C{k}", ls=ls,
                          label=f"{name} θ{i + 1}")
            ax[1, 0].plot(tr.t, 1e3 * tr.tip_deflections[:, i], color=f"C{k}", ls=ls, label=f"{name} tip {i + 1}")
    ax[0, 0].set_ylabel("hub angle [deg]")
    ax[1, 0].set_ylabel("tip deflection [mm]")
    ax[1, 0].set_xlabel("time [s]")
    ax[0, 0].legend(ncol=3, fontsize=8)
    ax[1, 0].legend(ncol=3, fontsize=8)
    if path is not None:
        save_figure(fig, path)
    return fig
