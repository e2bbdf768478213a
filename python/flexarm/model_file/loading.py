"""Loading models: :class:`ModelFile`, the arm of a model dict, files and presets (built by :mod:`.building`)."""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from ..arm import Arm
from .building import build_arm, locate, read_toml
from .reader import read_model_dict
from .schema import ModelFileError
from .torques import make_torques
from .writer import _write_text, dumps_toml


def arm_from_dict(d: Mapping, source: str = "<dict>"):
    """Build an :class:`flexarm.Arm` from a model dict (the schema of this module).

    Torque and simulation entries, if present, are validated and ignored; use
    :func:`model_from_dict` to keep them.
    """
    return build_arm(read_model_dict(d, source), source, Arm)


@dataclass
class ModelFile:
    """A loaded model: the arm plus the optional run settings of the file.

    ``torques``: the ``[[torques]]`` tables of the file (one
    ``{"type": ..., **parameters}`` per joint) or None; ``simulation``: dict
    with any of t_end, dt, method, q0, qd0;
    ``data``: the normalised dict (writable back with :meth:`to_toml`).
    """

    arm: Any
    name: str
    source: str
    description: str = ""
    torques: list[dict] | None = None
    simulation: dict = field(default_factory=dict)
    data: dict = field(default_factory=dict)

    def make_torques(self):
        """The torque input objects of the file's ``[[torques]]`` (None if absent)."""
        if self.torques is None:
            return None
        return make_torques(self.torques, self.source)

    def to_dict(self) -> dict:
        return copy.deepcopy(self.data)

    def to_toml(self, path: str | Path | None = None) -> str:
        return _write_text(dumps_toml(self.data), path)


def model_from_dict(d: Mapping, source: str = "<dict>", name: str | None = None) -> ModelFile:
    norm = read_model_dict(d, source)
    arm = build_arm(norm, source, Arm)
    return ModelFile(
        arm=arm,
        name=norm.get("name") or name or Path(source).stem,
        source=source,
        description=norm.get("description", ""),
        torques=norm.get("torques"),
        simulation=dict(norm.get("simulation", {})),
        data=norm,
    )


def load_model(path_or_preset: str | Path) -> ModelFile:
    """Load a model file, or a built-in preset by name (see ``flexarm presets``)."""
    path, source, name = locate(path_or_preset)
    return model_from_dict(read_toml(path), source, name=name)


def load_arm(path: str | Path):
    """The :class:`flexarm.Arm` of a model file or preset."""
    return load_model(path).arm
