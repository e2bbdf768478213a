"""The model of an environment: the arm, its torque limits, and per-episode randomisation.

``model=`` is a preset name, a model file path, a :class:`flexarm.ModelFile` or a
:class:`flexarm.Arm`. Domain randomisation rebuilds the arm for every episode
from draws of the chosen parameters (:data:`RANDOMIZABLE`); the shape (links,
modes) never changes, so the observation and action spaces stay the same.
"""

from __future__ import annotations

import math
from os import PathLike
from typing import Any, Callable, Mapping

import numpy as np

from .. import _core

__all__ = ["resolve_model", "resolve_torque_limits", "Randomization", "RANDOMIZABLE"]

# name → (description, unit, smallest valid value, whether the value may equal it)
RANDOMIZABLE: dict[str, tuple[str, str, float, bool]] = {
    "payload_mass": ("payload mass", "kg", 0.0, True),
    "payload_inertia": ("payload rotary inertia", "kg m²", 0.0, True),
    "flexural_rigidity_scale": ("factor on EI of every link", "", 0.0, False),
    "mass_per_length_scale": ("factor on ρ of every link", "", 0.0, False),
    "damping_ratio": ("modal damping ratio ζ of every mode", "", 0.0, True),
    "hub_friction": ("viscous friction of every hub", "N m s/rad", 0.0, True),
}


def resolve_model(model: Any, geometric_stiffening: bool | None = None, geometry: str | None = None):
    """The :class:`flexarm.Arm` of ``model`` (preset name, path, ModelFile or Arm), at the geometric level
    ``geometry`` ("linear", "stiffened", "exact"; or the older ``geometric_stiffening``) if given."""
    from ..arm import Arm
    from ..model_file import ModelFile, load_model

    if isinstance(model, _core.Arm):
        arm = model
    elif isinstance(model, ModelFile):
        arm = model.arm
    elif isinstance(model, (str, PathLike)):
        arm = load_model(model).arm
    else:
        raise ValueError(f"model = {model!r} is invalid: expected a preset name (flexarm.list_presets()), "
                         "a path to a model file, a flexarm.ModelFile or a flexarm.Arm")
    if not isinstance(arm, Arm):
        arm = Arm(arm.links, arm.hubs, arm.payload, tuple(arm.gravity), geometry=arm.geometry)
    if geometry is not None and geometric_stiffening is not None:
        raise ValueError(f"geometry = {geometry!r} and geometric_stiffening = {geometric_stiffening!r} are both "
                         "given: pass geometry ('linear', 'stiffened' or 'exact') only")
    if geometry is not None:
        if geometry not in ("linear", "stiffened", "exact"):
            raise ValueError(f"geometry = {geometry!r} is invalid: expected 'linear', 'stiffened' or 'exact' "
                             "(docs/theory.md §3, §8, §19), or None (the model's own level)")
        arm = arm.with_geometry(geometry)
    if geometric_stiffening is not None:
        if not isinstance(geometric_stiffening, bool):
            raise ValueError(f"geometric_stiffening = {geometric_stiffening!r} is invalid: expected True, False "
                             "or None (the model's own setting)")
        arm = arm.with_geometric_stiffening(geometric_stiffening)
    return arm


def resolve_torque_limits(arm, torque_limit) -> np.ndarray:
    """Per-joint torque limits [N m]: ``torque_limit`` (a number or one per joint) or the model's."""
    n = arm.n_links
    if torque_limit is None:
        limits = np.asarray(arm.torque_limits, dtype=float)
        missing = [i for i in range(n) if not math.isfinite(limits[i])]
        if missing:
            raise ValueError(
                f"torque_limit = None is invalid for this model: joint(s) {missing} have no torque limit; "
                "give torque_limit= (one number, or one per joint [N m]) or set `torque_limit` in the model "
                "file's [[hubs]] tables")
        return limits
    limits = np.broadcast_to(np.asarray(torque_limit, dtype=float), (n,)).copy() \
        if np.ndim(torque_limit) == 0 else np.asarray(torque_limit, dtype=float)
    if limits.shape != (n,) or not np.all(np.isfinite(limits)) or not np.all(limits > 0):
        raise ValueError(f"torque_limit = {torque_limit!r} is invalid: expected a positive finite torque [N m] "
                         f"or one per joint ({n})")
    return limits


class Randomization:
    """Per-episode draws of arm parameters.

    ``spec`` maps a name of :data:`RANDOMIZABLE` to a distribution: a pair
    ``(low, high)`` (uniform), ``{"uniform": (low, high)}``,
    ``{"loguniform": (low, high)}`` (low > 0), ``{"normal": (mean, std), "clip": (low, high)}``
    or a callable ``f(rng) -> value``. Parameters are drawn in the order of
    :data:`RANDOMIZABLE`, each from the episode's generator.
    """

    def __init__(self, spec: Mapping[str, Any] | None):
        self.spec: dict[str, Callable[[np.random.Generator], float]] = {}
        spec = dict(spec or {})
        for name in spec:
            if name not in RANDOMIZABLE:
                raise ValueError(f"randomize[{name!r}] is unknown: expected one of {', '.join(RANDOMIZABLE)}")
        for name in RANDOMIZABLE:  # a fixed order, whatever the order of the dict
            if name in spec:
                self.spec[name] = self._sampler(name, spec[name])

    def __bool__(self) -> bool:
        return bool(self.spec)

    @staticmethod
    def _check_value(name: str, value: float, what: str) -> float:
        _, unit, lo, closed = RANDOMIZABLE[name]
        if not math.isfinite(value) or value < lo or (value == lo and not closed):
            bound = f">= {lo:g}" if closed else f"> {lo:g}"
            raise ValueError(f"randomize[{name!r}] {what} {value!r} is out of range: expected a finite value "
                             f"{bound}{' ' + unit if unit else ''}")
        return value

    def _sampler(self, name: str, dist: Any) -> Callable[[np.random.Generator], float]:
        if callable(dist):
            return lambda rng: self._check_value(name, float(dist(rng)), "gave")
        if isinstance(dist, Mapping):
            kinds = [k for k in ("uniform", "loguniform", "normal") if k in dist]
            if len(kinds) != 1 or set(dist) - {kinds[0], "clip"}:
                raise ValueError(f"randomize[{name!r}] = {dist!r} is invalid: expected (low, high), "
                                 "{'uniform': (low, high)}, {'loguniform': (low, high)}, "
                                 "{'normal': (mean, std), 'clip': (low, high)} or a callable")
            kind, args = kinds[0], dist[kinds[0]]
        else:
            kind, args = "uniform", dist
        try:
            a, b = (float(x) for x in args)
        except (TypeError, ValueError):
            raise ValueError(f"randomize[{name!r}] = {dist!r} is invalid: expected two numbers") from None
        if kind == "normal":
            if not (math.isfinite(a) and math.isfinite(b) and b >= 0):
                raise ValueError(f"randomize[{name!r}]: normal (mean, std) = ({a}, {b}) is invalid: expected std >= 0")
            clip = dist.get("clip")
            if clip is None:
                raise ValueError(f"randomize[{name!r}]: a normal distribution needs 'clip': (low, high) inside the "
                                 "valid range (a draw must never leave it)")
            lo, hi = (float(x) for x in clip)
            self._check_value(name, lo, "clip low")
            self._check_value(name, hi, "clip high")
            if hi < lo:
                raise ValueError(f"randomize[{name!r}]: clip = ({lo}, {hi}) is invalid: expected low <= high")
            return lambda rng: float(np.clip(rng.normal(a, b), lo, hi))
        self._check_value(name, a, "low")
        self._check_value(name, b, "high")
        if b < a:
            raise ValueError(f"randomize[{name!r}] = ({a}, {b}) is invalid: expected low <= high")
        if kind == "loguniform":
            if a <= 0:
                raise ValueError(f"randomize[{name!r}]: loguniform low = {a} is invalid: expected > 0")
            la, lb = math.log(a), math.log(b)
            return lambda rng: float(math.exp(rng.uniform(la, lb)))
        return lambda rng: float(rng.uniform(a, b))

    def draw(self, rng: np.random.Generator) -> dict[str, float]:
        return {name: sample(rng) for name, sample in self.spec.items()}

    @staticmethod
    def build(base, values: Mapping[str, float]):
        """The arm ``base`` with the drawn ``values`` applied (a new :class:`flexarm.Arm`)."""
        from ..arm import Arm

        if not values:
            return base
        links = []
        for link in base.links:
            rho = link.mass_per_length * values.get("mass_per_length_scale", 1.0)
            ei = link.flexural_rigidity * values.get("flexural_rigidity_scale", 1.0)
            zeta = values["damping_ratio"] if "damping_ratio" in values else list(link.damping_ratio)
            links.append(_core.Link(link.length, rho, ei, link.modes, zeta, link.tip_mass, link.tip_inertia))
        hubs = [_core.Hub(h.mass, h.inertia, values.get("hub_friction", h.friction), h.torque_limit, h.joint)
                for h in base.hubs]  # an elastic joint (h.joint) is kept as it is
        payload = _core.Payload(values.get("payload_mass", base.payload.mass),
                                values.get("payload_inertia", base.payload.inertia))
        return Arm(links, hubs, payload, tuple(base.gravity), geometry=base.geometry)
