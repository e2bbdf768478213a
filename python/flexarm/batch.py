"""Many independent simulations in one call, on the C++ thread pool.

:func:`simulate_batch` runs each case exactly as :func:`flexarm.simulate`
would (same validation, same integrators, bit-identical results) but on a
pool of C++ threads with the GIL released, one workspace per thread
(``cpp/include/flexarm/batch.hpp``). A case that fails — a step above the
stability limit of its arm, a diverging state, a wrong ``q0`` length — does
not stop the others: with ``errors="return"`` its slot holds a
:class:`SimulationError` instead of a :class:`Trajectory`.

Python callables as torques cannot run in a batch (they would need the GIL
in every thread); use the profiles, :class:`JointPD` or sampled arrays.
"""

from __future__ import annotations

import numbers
import operator
from typing import Any, Sequence

import numpy as np

from . import _core
from .settings import DEFAULT, simulation_settings
from .simulation import Trajectory, _trajectory_from_run

__all__ = ["simulate_batch", "SimulationError"]

_PROFILES = (_core.Constant, _core.Step, _core.BangBang, _core.Sine, _core.Table, _core.Shaped, _core.JointPD,
             _core.StateFeedback)


class SimulationError(ValueError):
    """A case of :func:`simulate_batch` that failed.

    ``case`` is its index in the batch and ``message`` the error of the
    simulation (what :func:`flexarm.simulate` would have raised as ValueError).
    """

    def __init__(self, case: int, message: str):
        super().__init__(f"case {case}: {message}")
        self.case = case
        self.message = message

    def __reduce__(self):
        return (SimulationError, (self.case, self.message))


def _is_number(x: Any) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool) or (isinstance(x, np.ndarray) and x.ndim == 0)


def _is_case_list(torques: Any) -> bool:
    """True when torques holds one torque set per case (see simulate_batch)."""
    return (isinstance(torques, (list, tuple)) and len(torques) > 0 and
            all(isinstance(e, (list, tuple, _core.StateFeedback)) or (isinstance(e, np.ndarray) and e.ndim == 2)
                for e in torques))


def _check_not_callable(x: Any, name: str) -> None:
    if callable(x) and not isinstance(x, _PROFILES):
        raise ValueError(f"{name} = {x!r} is invalid: Python callables are not allowed as torques in "
                         "simulate_batch (every case runs on a C++ thread without the GIL); use the profiles "
                         "(Constant, Step, BangBang, Sine, Table), JointPD or arrays sampled at the output times, "
                         "or flexarm.simulate for a callable")


def _torque_set(torques: Any, n: int, times: np.ndarray, name: str) -> list:
    """One case's torques as a list of n profile objects (arrays become Tables), or a StateFeedback."""
    if isinstance(torques, _core.StateFeedback):
        return torques
    _check_not_callable(torques, name)
    K = len(times)
    if isinstance(torques, np.ndarray) and torques.ndim == 2:
        if torques.shape != (K, n):
            raise ValueError(f"{name} has shape {torques.shape}: a torque array must have shape (K, n_links) = "
                             f"({K}, {n}), one row per output time")
        values = np.asarray(torques, dtype=float)
        return [_core.Table(times, values[:, j]) for j in range(n)]
    if not isinstance(torques, (list, tuple)):
        raise ValueError(f"{name} = {torques!r} is invalid: expected a list with one entry per joint ({n}), "
                         "a (K, n_links) array or a StateFeedback")
    if len(torques) != n:
        raise ValueError(f"{name} has {len(torques)} entries: expected one per joint ({n})")
    out = []
    for i, e in enumerate(torques):
        entry = f"{name}[{i}]"
        if isinstance(e, _PROFILES):
            out.append(e)
            continue
        if _is_number(e):
            out.append(_core.Constant(float(e)))
            continue
        _check_not_callable(e, entry)
        try:
            column = np.asarray(e, dtype=float)
        except (TypeError, ValueError):
            column = None
        if column is None or column.ndim != 1:
            raise ValueError(f"{entry} = {e!r} is invalid: expected a number, a profile (Constant, Step, BangBang, "
                             "Sine, Table, Shaped, JointPD) or an array of torques at the output times")
        if column.shape[0] != K:
            raise ValueError(f"{entry} has {column.shape[0]} samples: an array of torques must have one sample per "
                             f"output time ({K} here, see flexarm.output_times(t_end, dt, record_every))")
        out.append(_core.Table(times, column))
    return out


def _initial_states(x: Any, count: int, name: str) -> list:
    """None, one vector for every case, or one vector (or None) per case."""
    if x is None:
        return [None] * count
    per_case = (isinstance(x, (list, tuple)) and len(x) > 0 and
                all(e is None or isinstance(e, (list, tuple, np.ndarray)) for e in x)) or \
               (isinstance(x, np.ndarray) and x.ndim == 2)
    if not per_case:
        return [x] * count
    if len(x) != count:
        raise ValueError(f"{name} has {len(x)} entries: expected one initial state for all cases or one per case "
                         f"({count})")
    return list(x)


def simulate_batch(
    arms,
    torques,
    t_end: float,
    dt: float | None = None,
    q0=None,
    qd0=None,
    method: str = DEFAULT,
    record_every: int = DEFAULT,
    rtol: float = DEFAULT,
    atol: float = DEFAULT,
    threads: int | None = None,
    errors: str = "raise",
    check_stability: bool = DEFAULT,
    rho_inf: float = DEFAULT,
    *,
    tolerance: float = DEFAULT,
    output_dt: float = DEFAULT,
    angle_floor: float = DEFAULT,
    length_floor: float = DEFAULT,
    torque_floor: float = DEFAULT,
    monitor_interval: int = DEFAULT,
    max_steps: int = DEFAULT,
    clip_torques: bool = DEFAULT,
    tangent: str = DEFAULT,
) -> list:
    """Run many independent simulations in parallel (same arguments as :func:`flexarm.simulate`).

    arms: one :class:`flexarm.Arm` for every case, or a list with one per case.
    torques: one torque set for every case (a list with one entry per joint, or a
        (K, n_links) array, or a :class:`StateFeedback`, as for ``simulate``), or a list with one set per case.
        A list whose entries are all lists, tuples or 2-D arrays is read as one set
        per case; a sampled per-joint torque must therefore be a 1-D NumPy array.
        Python callables are refused (ValueError).
    t_end, dt, method, record_every, rtol, atol, check_stability, rho_inf, tolerance, output_dt, angle_floor,
        length_floor, torque_floor, monitor_interval, max_steps, clip_torques, tangent: as
        for ``simulate``, the same for every case (neither dt nor tolerance: the tolerance mode with
        tolerance 1e-3; each case chooses its own step).
    q0, qd0: None (zero), one vector for every case, or a list (or 2-D array) with
        one vector (or None) per case.
    threads: worker threads (None or 0: one per hardware thread; never more than
        the number of cases). Results do not depend on it.
    errors: ``"raise"`` — raise the :class:`SimulationError` of the first failed case
        (after all cases ran); ``"return"`` — put it in that case's slot.

    The number of cases is the length of the list(s); when both arms and torques
    are lists they must have the same length. Returns a list of :class:`Trajectory`
    (or :class:`SimulationError` for failed cases with errors="return"), in case
    order, each identical to ``simulate`` of that case alone.
    """
    s = simulation_settings(dt=dt, method=method, record_every=record_every, rtol=rtol, atol=atol,
                            check_stability=check_stability, rho_inf=rho_inf, tolerance=tolerance,
                            output_dt=output_dt, angle_floor=angle_floor, length_floor=length_floor,
                            torque_floor=torque_floor, monitor_interval=monitor_interval, max_steps=max_steps,
                            clip_torques=clip_torques, tangent=tangent)
    method, record_every, rtol, atol = s["method"], s["record_every"], s["rtol"], s["atol"]
    check_stability, rho_inf, tol_value, out_dt = s["check_stability"], s["rho_inf"], s["tolerance"], s["output_dt"]
    if errors not in ("raise", "return"):
        raise ValueError(f"errors = {errors!r} is invalid: expected 'raise' or 'return'")
    if threads is None:
        threads = 0
    try:
        threads = operator.index(threads)
    except TypeError:
        raise ValueError(f"threads = {threads!r} is invalid: expected a whole number >= 1, or None") from None
    if threads < 0:
        raise ValueError(f"threads = {threads} is invalid: expected a whole number >= 1, or None (0 also means "
                         "one per hardware thread)")
    if tol_value != 0.0:
        try:
            dt = _core.output_spacing(float(t_end), out_dt)  # the output times (sampled torques), checks t_end
        except (TypeError, ValueError):
            raise ValueError(f"t_end = {t_end!r} is invalid: expected a number") from None
    values = {}
    for name, v in (("t_end", t_end), ("dt", dt)):
        try:
            values[name] = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"{name} = {v!r} is invalid: expected a number") from None
    t_end, dt = values["t_end"], values["dt"]
    _core.generalized_alpha_parameters(rho_inf)  # checks rho_inf once for all cases
    times = np.asarray(_core.output_times(t_end, dt, record_every))  # checks t_end, dt, record_every

    if isinstance(arms, _core.Arm):
        arm_list = None
    elif isinstance(arms, (list, tuple)):
        if len(arms) == 0:
            raise ValueError("arms is an empty list: expected a flexarm.Arm or a non-empty list of them")
        for k, a in enumerate(arms):
            if not isinstance(a, _core.Arm):
                raise ValueError(f"arms[{k}] = {a!r} is invalid: expected a flexarm.Arm")
        arm_list = list(arms)
    else:
        raise ValueError(f"arms = {arms!r} is invalid: expected a flexarm.Arm or a list of them")

    _check_not_callable(torques, "torques")
    torque_sets = list(torques) if _is_case_list(torques) else None
    if arm_list is not None and torque_sets is not None and len(arm_list) != len(torque_sets):
        raise ValueError(f"arms has {len(arm_list)} entries and torques {len(torque_sets)} torque sets: give one "
                         "torque set per arm, or one set for all")
    count = len(arm_list) if arm_list is not None else len(torque_sets) if torque_sets is not None else 1
    if arm_list is None:
        arm_list = [arms] * count
    names = [f"torques[{k}]" for k in range(count)] if torque_sets is not None else ["torques"] * count
    if torque_sets is None:
        torque_sets = [torques] * count

    converted, cache = [], {}
    for k in range(count):
        key = (id(torque_sets[k]), arm_list[k].n_links)
        if key not in cache:  # a shared set is converted once per joint count
            cache[key] = _torque_set(torque_sets[k], arm_list[k].n_links, times, names[k])
        converted.append(cache[key])
    q0s = _initial_states(q0, count, "q0")
    qd0s = _initial_states(qd0, count, "qd0")

    runs = _core.simulate_batch(arm_list, converted, t_end, dt, q0s, qd0s, method, record_every, rtol, atol,
                                bool(check_stability), threads, rho_inf, tol_value, out_dt, s["clip_torques"],
                                s["tangent"], s["angle_floor"], s["length_floor"], s["torque_floor"],
                                s["monitor_interval"], max(1, s["max_steps"]))
    results: list = []
    for k, run in enumerate(runs):
        if isinstance(run, str):
            results.append(SimulationError(k, run))
            continue
        results.append(_trajectory_from_run(run, arm_list[k]))
    if errors == "raise":
        failed = [r for r in results if isinstance(r, SimulationError)]
        if failed:
            first = failed[0]
            more = f" ({len(failed) - 1} more cases failed; errors='return' keeps every result)" if len(failed) > 1 \
                else ""
            raise SimulationError(first.case, first.message + more)
    return results
