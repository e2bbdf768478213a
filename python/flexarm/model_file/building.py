"""Building an arm from a normalised document, and finding and reading model files and presets.

Below :mod:`.loading` and :class:`flexarm.Arm`: nothing here imports the Arm class (it is given),
so that ``Arm.from_dict`` and ``Arm.from_toml`` build through this module without an import cycle.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Mapping

from .. import _core
from ..presets import list_presets, preset_path
from .schema import ModelFileError


def _build_link(ld: Mapping, key: str, source: str):
    """The core Link of one normalised [[links]] table (ρ and EI from its `section` if it has one)."""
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
    """The core Hub of one normalised [[hubs]] table, with its ElasticJoint if it has a `joint`."""
    from .. import _core

    joint = None
    if "joint" in h:
        j = h["joint"]
        try:
            joint = _core.ElasticJoint(stiffness=j["stiffness"], rotor_inertia=j["rotor_inertia"],
                                       gear_ratio=j["gear_ratio"], damping=j["damping"],
                                       motor_friction=j["motor_friction"], rotor=j["rotor"])
        except ValueError as err:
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


def build_arm(d: dict, source: str, cls):
    """An arm of class `cls` (flexarm.Arm or a subclass) from a normalised dict (output of read_model_dict)."""
    links = [_build_link(ld, f"links[{i}]", source) for i, ld in enumerate(d["links"])]
    hubs = [_build_hub(h, f"hubs[{i}]", source) for i, h in enumerate(d["hubs"])]
    payload = _core.Payload(d["payload"]["mass"], d["payload"]["inertia"])
    keywords = _arm_keywords(d, source)  # names its own key (outside the try: not wrapped twice)
    try:
        return cls(links, hubs, payload, **keywords)
    except ValueError as err:
        raise ModelFileError(source, "", str(err)) from err


def read_toml(path: Path) -> dict:
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except FileNotFoundError:
        raise ModelFileError(str(path), "", "no such file", "a path to a .toml model file or a preset name") from None
    if raw.startswith(b"\xef\xbb\xbf"):  # a UTF-8 byte-order mark (some Windows editors write one)
        raw = raw[3:]
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        line = raw[:err.start].count(b"\n") + 1
        raise ModelFileError(str(path), "", f"not UTF-8 text (byte 0x{raw[err.start]:02x} on line {line})",
                             "a TOML model file saved as UTF-8") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ModelFileError(str(path), "", f"not valid TOML ({err})", "a TOML model file") from err


def locate(path_or_preset: str | Path) -> tuple[Path, str, str | None]:
    """(file, source, preset name or None) of a model file path or a preset name."""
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
