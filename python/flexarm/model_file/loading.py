"""Building models: the arm of a normalised document, :class:`ModelFile`, and loading files or presets."""

from __future__ import annotations

import copy
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from .reader import read_model_dict
from .schema import ModelFileError
from .torques import make_torques
from .writer import _write_text, dumps_toml


def _arm_class():
    import flexarm

    return flexarm.Arm


def _build_link(ld: Mapping, key: str, source: str):
    """The core Link of one normalised [[links]] table (ρ and EI from its `section` if it has one)."""
    from .. import _core

    try:
        if "section" in ld:
            s = ld["section"]
            bar = _core.Link.rectangular(ld["length"], s["width"], s["depth"], s["youngs_modulus"],
                                         s["density"], ld["modes"])
            rho, ei = bar.mass_per_length, bar.flexural_rigidity
        else:
            rho, ei = ld["mass_per_length"], ld["flexural_rigidity"]
        return _core.Link(ld["length"], rho, ei, ld["modes"], ld.get("damping_ratio", 0.0),
                          ld.get("tip_mass"), ld.get("tip_inertia"))
    except ValueError as err:  # the core's check, with the file's key in front
        raise ModelFileError(source, key, str(err)) from err


def _build_hub(h: Mapping, key: str, source: str):
    """The core Hub of one normalised [[hubs]] table, with its elastic joint if it has one."""
    from .. import _core

    joint = None
    if "joint" in h:
        try:
            joint = _core.ElasticJoint(**h["joint"])
        except ValueError as err:  # the core's check ("joint.stiffness ..."), with the file's key in front
            raise ModelFileError(source, f"{key}.joint", str(err)) from err
    return _core.Hub(h["mass"], h["inertia"], h["friction"], h.get("torque_limit", float("inf")), joint)


GEOMETRIES = ("linear", "stiffened", "exact")


def _geometry(d: Mapping, source: str) -> str | None:
    """The geometric level of a normalised document: `geometry`, or the earlier
    `geometric_stiffening` (true: 'stiffened', false: 'linear'); None: the default."""
    geometry = d.get("geometry")
    stiff = d.get("geometric_stiffening")
    if geometry is not None and geometry not in GEOMETRIES:
        raise ModelFileError(source, "geometry", f"got {geometry!r}", "'linear', 'stiffened' or 'exact'")
    if stiff is None:
        return geometry
    spelled = "stiffened" if stiff else "linear"
    if geometry is not None and geometry != spelled:
        raise ModelFileError(source, "geometric_stiffening",
                             f"got {str(bool(stiff)).lower()} beside geometry = {geometry!r}",
                             "only one of the two keys (geometry = 'linear', 'stiffened' or 'exact')")
    return spelled


def _arm_keywords(d: Mapping, source: str = "<dict>") -> dict:
    """The keyword arguments of Arm(...) from the arm-wide keys of a normalised document."""
    out = {"gravity": tuple(d["gravity"])}
    geometry = _geometry(d, source)
    if geometry is not None:
        out["geometry"] = geometry
    return out


def _build_arm(d: dict, source: str):
    """Arm from a normalised dict (output of read_model_dict)."""
    from .. import _core

    links = [_build_link(ld, f"links[{i}]", source) for i, ld in enumerate(d["links"])]
    hubs = [_build_hub(h, f"hubs[{i}]", source) for i, h in enumerate(d["hubs"])]
    payload = _core.Payload(d["payload"]["mass"], d["payload"]["inertia"])
    try:
        return _arm_class()(links, hubs, payload, **_arm_keywords(d, source))
    except ValueError as err:
        raise ModelFileError(source, "", str(err)) from err


def arm_from_dict(d: Mapping, source: str = "<dict>"):
    """Build an :class:`flexarm.Arm` from a model dict (the schema of this module).

    Torque and simulation entries, if present, are validated and ignored; use
    :func:`model_from_dict` to keep them.
    """
    return _build_arm(read_model_dict(d, source), source)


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
    arm = _build_arm(norm, source)
    return ModelFile(
        arm=arm,
        name=norm.get("name") or name or Path(source).stem,
        source=source,
        description=norm.get("description", ""),
        torques=norm.get("torques"),
        simulation=dict(norm.get("simulation", {})),
        data=norm,
    )


def _read_toml(path: Path) -> dict:
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise ModelFileError(str(path), "", "no such file", "a path to a .toml model file or a preset name") from None
    except tomllib.TOMLDecodeError as err:
        raise ModelFileError(str(path), "", f"not valid TOML ({err})", "a TOML model file") from err


def _locate(path_or_preset: str | Path) -> tuple[Path, str, str | None]:
    """(file, source, preset name or None) of a model file path or a preset name."""
    from ..presets import list_presets, preset_path

    p = Path(path_or_preset)
    if p.is_file():
        return p, str(p), None
    name = str(path_or_preset)
    if name in list_presets():
        pp = preset_path(name)
        return pp, f"preset {name} ({pp.name})", name
    raise ModelFileError(
        name, "", "no such file or preset",
        "a path to a .toml model file or one of the presets: " + ", ".join(list_presets()))


def load_model(path_or_preset: str | Path) -> ModelFile:
    """Load a model file, or a built-in preset by name (see ``flexarm presets``)."""
    path, source, name = _locate(path_or_preset)
    return model_from_dict(_read_toml(path), source, name=name)


def load_arm(path: str | Path):
    """The :class:`flexarm.Arm` of a model file or preset."""
    return load_model(path).arm
