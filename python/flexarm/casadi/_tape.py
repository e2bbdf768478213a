"""Replay of the recorded model on casadi.SX and the named parameters.

The C++ core records its templated equations once on an operation tape
(``flexarm._core._record_tape``: op codes, operands, constants, the input and
output nodes); :func:`replay` turns that straight-line program into an SX
expression in one loop. See docs/casadi.md.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .. import _core

# Op codes of the tape (cpp/src/tape.hpp).
_INPUT, _CONSTANT, _ADD, _SUB, _MUL, _DIV, _NEG, _SIN, _COS, _SQRT, _ASIN = range(11)
_UNARY = {_NEG: lambda a: -a, _SIN: ca.sin, _COS: ca.cos, _SQRT: ca.sqrt, _ASIN: ca.asin}


def record(arm, what: str, with_parameters: bool = False, link: int = 0, x: float = 0.0) -> dict:
    """The tape of `what` for `arm` (numpy arrays)."""
    return _core._record_tape(arm, what, with_parameters, link, x)


def replay(tape: dict, inputs) -> list:
    """The tape's outputs as SX scalars, given one SX scalar (or float) per tape input."""
    ops = tape["op"].tolist()
    a0 = tape["arg0"].tolist()
    a1 = tape["arg1"].tolist()
    values = tape["value"].tolist()
    if len(inputs) != len(tape["inputs"]):
        raise ValueError(f"the tape takes {len(tape['inputs'])} inputs, got {len(inputs)}")
    v: list = [None] * len(ops)
    for i, op in enumerate(ops):
        if op == _MUL:
            v[i] = v[a0[i]] * v[a1[i]]
        elif op == _ADD:
            v[i] = v[a0[i]] + v[a1[i]]
        elif op == _SUB:
            v[i] = v[a0[i]] - v[a1[i]]
        elif op == _CONSTANT:
            v[i] = values[i]
        elif op == _DIV:
            v[i] = v[a0[i]] / v[a1[i]]
        elif op == _INPUT:
            v[i] = inputs[a0[i]]
        else:
            v[i] = _UNARY[op](v[a0[i]])
    return [v[o] for o in tape["outputs"].tolist()]


def column(values) -> ca.SX:
    """A column SX from a list of SX scalars and floats."""
    return ca.vertcat(*[ca.SX(e) for e in values]) if values else ca.SX(0, 1)


def scalars(sym: ca.SX) -> list:
    """The entries of an SX column as a list of SX scalars."""
    return [sym[k] for k in range(sym.numel())]


# ---------------------------------------------------------------------------
# Named physical parameters (docs/casadi.md "Symbolic parameters").
# ---------------------------------------------------------------------------

def parameter_slots(arm) -> dict[str, tuple[int, float]]:
    """Every parameter name → (slot in the tape's parameter block, nominal value).

    The block is gravity (x, y), then the arm's parameters π in the order of
    ``arm.parameter_names()``: per link its density scale, rigidity scale and
    modal damping coefficients c_ij = 2 ζ_ij ω_ij; per hub its mass, inertia
    and friction; the payload's mass and inertia.
    """
    g = arm.gravity
    slots: dict[str, tuple[int, float]] = {"gravity_x": (0, float(g[0])), "gravity_y": (1, float(g[1]))}
    for k, (name, value) in enumerate(zip(arm.parameter_names(), arm.parameters())):
        slots[name] = (2 + k, float(value))
    return slots


def block_size(arm) -> int:
    return 2 + len(arm.parameter_names())


def expand_names(arm, params) -> list[str]:
    """The parameter names in order ('gravity' stands for gravity_x, gravity_y)."""
    if isinstance(params, str) or not hasattr(params, "__iter__"):
        raise ValueError(f"params = {params!r} is invalid: expected a list of parameter names, e.g. ['gravity_y']")
    if isinstance(params, (set, frozenset, dict)):
        raise ValueError(f"params = {params!r} is invalid: a {type(params).__name__} has no order, and the order of "
                         "params is the order of the function's input p; give a list, e.g. ['gravity_y']")
    slots = parameter_slots(arm)
    names: list[str] = []
    unknown: list[str] = []
    for name in params:
        if not isinstance(name, str):
            raise ValueError(f"params entry {name!r} is invalid: expected a parameter name (str)")
        expanded = ["gravity_x", "gravity_y"] if name == "gravity" else [name]
        for e in expanded:
            if e not in slots:
                unknown.append(e)
            elif e in names:
                raise ValueError(f"params names {e!r} twice: give each parameter once")
            else:
                names.append(e)
    if unknown:
        raise ValueError(
            f"params: unknown parameter name(s) {', '.join(repr(u) for u in unknown)}; "
            f"known for this arm: {', '.join(['gravity'] + list(slots))}"
        )
    return names


def parameter_block(arm, names: list[str], p: ca.SX) -> list:
    """The tape's parameter inputs: p's entries in the named slots, nominal values elsewhere."""
    slots = parameter_slots(arm)
    block: list = [0.0] * block_size(arm)
    for _, (slot, nominal) in slots.items():
        block[slot] = nominal
    for k, name in enumerate(names):
        block[slots[name][0]] = p[k]
    return block


def nominal(arm, names: list[str]) -> np.ndarray:
    """The nominal value of each named parameter (the arm's own)."""
    slots = parameter_slots(arm)
    return np.array([slots[n][1] for n in names], dtype=float)
