"""Built-in model files (TOML), shipped with the package.

``list_presets()`` gives their names, ``preset_path(name)`` the file; load one
with ``flexarm.load_model(name)`` or ``flexarm.Arm.from_toml(preset_path(name))``.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["list_presets", "preset_path", "PRESET_DIR"]

PRESET_DIR = Path(__file__).resolve().parent


def list_presets() -> list[str]:
    """Names of the built-in presets, sorted."""
    return sorted(p.stem for p in PRESET_DIR.glob("*.toml"))


def preset_path(name: str) -> Path:
    """Path of the model file of preset `name` (ValueError naming the presets if unknown)."""
    path = PRESET_DIR / f"{name}.toml"
    if not path.is_file():
        raise ValueError(f"preset = {name!r} is unknown: expected one of {', '.join(list_presets())}")
    return path
