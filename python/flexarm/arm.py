"""The arm model as Python sees it.

:class:`Arm` is the C++ model (``flexarm._core.Arm``: dynamics, kinematics and
linear analysis, see its docstrings) plus file and dictionary I/O.
"""

from __future__ import annotations

from os import PathLike
from typing import Any

from . import _core


class Arm(_core.Arm):
    __doc__ = _core.Arm.__doc__

    @classmethod
    def from_toml(cls, path: str | PathLike[str]) -> "Arm":
        """Read an arm from a TOML model file or a preset name."""
        from .model_file.building import locate, read_toml

        file, source, _ = locate(path)
        return cls.from_dict(read_toml(file), source)

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "<dict>") -> "Arm":
        """Build an arm from the dictionary form of a model file (its torque and simulation entries
        are checked and ignored)."""
        from .model_file.building import build_arm
        from .model_file.reader import read_model_dict

        return build_arm(read_model_dict(data, source), source, cls)

    def to_dict(self) -> dict[str, Any]:
        """The dictionary form of this arm (the [arm] part of a model file)."""
        from .model_file.writer import arm_to_dict

        return arm_to_dict(self)

    def to_toml(self, path: str | PathLike[str] | None = None) -> str:
        """This arm as TOML text; also written to `path` when given."""
        from .model_file.writer import arm_to_toml

        return arm_to_toml(self, path)

    def with_gravity(self, gravity) -> "Arm":
        """The same arm with another gravity vector [m/s²]."""
        return Arm(self.links, self.hubs, self.payload, gravity, geometry=self.geometry)

    def with_geometric_stiffening(self, on: bool = True) -> "Arm":
        """The same arm with geometric stiffening (docs/theory.md §8) on ('stiffened') or off ('linear')."""
        return Arm(self.links, self.hubs, self.payload, tuple(self.gravity), geometric_stiffening=on)

    def with_geometry(self, geometry: str) -> "Arm":
        """The same arm at another geometric level: 'linear', 'stiffened' or 'exact' (docs/theory.md §19)."""
        return Arm(self.links, self.hubs, self.payload, tuple(self.gravity), geometry=geometry)

    def with_torque_limits(self, limits) -> "Arm":
        """The same arm with per-joint motor torque limits [N m] (one value per joint, > 0;
        ``inf`` or None for no limit), stored on the hubs (``hubs[i].torque_limit``).

        The limits are data for planners, controllers and :mod:`flexarm.envs`;
        :func:`flexarm.simulate` clips to them only with ``clip_torques=True``.
        """
        import math

        if limits is None:
            limits = [math.inf] * self.n_links
        try:
            values = [math.inf if v is None else float(v) for v in limits]
        except TypeError:
            values = [float(limits)] * self.n_links  # one number for every joint
        if len(values) != self.n_links:
            raise ValueError(f"limits has {len(values)} entries, expected one per joint ({self.n_links})")
        hubs = [_core.Hub(h.mass, h.inertia, h.friction, v, h.joint) for h, v in zip(self.hubs, values)]
        return Arm(self.links, hubs, self.payload, tuple(self.gravity), geometry=self.geometry)

    def __reduce__(self):
        # type(self): a subclass (as from_dict builds) comes back as itself, with its attributes (set
        # by _rebuild: the core class's own __setstate__ takes only its tuple)
        return (_rebuild, (type(self), (self.links, self.hubs, self.payload, tuple(self.gravity), None, self.geometry),
                           dict(self.__dict__)))

    def __repr__(self) -> str:
        modes = ", ".join(str(self.mode_count(i)) for i in range(self.n_links))
        elastic = f", elastic_joints={tuple(self.elastic_joints)}" if self.n_elastic else ""
        return (
            f"Arm(n_links={self.n_links}, modes=({modes}){elastic}, dof={self.dof}, "
            f"gravity=({self.gravity[0]:g}, {self.gravity[1]:g}), geometry={self.geometry!r})"
        )


def _rebuild(cls, args, attributes):
    """An unpickled (or copied) arm: cls(*args) with the instance attributes it had."""
    arm = cls(*args)
    arm.__dict__.update(attributes)
    return arm
