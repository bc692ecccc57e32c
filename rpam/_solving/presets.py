"""The paper's set-ups as data (``presets.toml``), looked up by name."""

from __future__ import annotations

import math
import tomllib
from importlib import resources
from types import MappingProxyType

__all__ = ["PRESETS", "get_preset"]


def _load():
    raw = tomllib.loads(resources.files(__package__).joinpath("presets.toml").read_text("utf-8"))
    out = {}
    for name, p in raw.items():
        p = dict(p)
        for key in ("A", "omega"):
            if f"{key}_pi" in p:
                p[key] = p.pop(f"{key}_pi") * math.pi
        p["name"] = name
        out[name] = MappingProxyType(p)
    return MappingProxyType(out)


#: Preset name -> settings (read-only). A [1/s] and omega [rad/s] as floats, angles in deg.
PRESETS = _load()


def get_preset(name: str):
    """One preset by name; the error lists the names that exist."""
    try:
        return PRESETS[name]
    except KeyError:
        from .validate import ParameterError

        raise ParameterError("preset", name, "one of " + ", ".join(PRESETS)) from None
