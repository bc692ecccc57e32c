"""tests/browser's helpers (served.py: a free port, chromium and its flags; pagekit.py: a
page's data sources and texts), loaded by path: tests/browser is not a package."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

BROWSER_TESTS = Path(__file__).resolve().parents[1] / "browser"


def _load(name):
    spec = importlib.util.spec_from_file_location(f"rpam_compat_{name}", BROWSER_TESTS / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


served = _load("served")
pagekit = _load("pagekit")
