"""The supported window is written once (rpam_explorer/compat.py SUPPORTED) and said the same
everywhere: pyproject's [app] ranges, and the oldest pair that tests/run.sh's compatibility
job installs is the window's lower bounds."""

from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "app"))

from rpam_explorer import compat  # noqa: E402


def _app_requirements():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = (Requirement(r) for r in project["optional-dependencies"]["app"])
    return {r.name.lower(): r.specifier for r in reqs}


def test_pyprojects_app_ranges_are_the_supported_window():
    app = _app_requirements()
    for name in compat.SUPPORTED:
        assert app[name] == Requirement(compat.spec(name)).specifier, (name, str(app[name]), compat.spec(name))


def test_the_compatibility_job_installs_the_windows_lower_bounds():
    text = (ROOT / "tests" / "run.sh").read_text()
    pins = dict(re.findall(r"\b([a-z]+)==([0-9][0-9.]*)", re.search(r"COMPAT_PINS=\((.*?)\)", text, re.S).group(1)))
    for name, (low, _high) in compat.SUPPORTED.items():
        assert Version(pins[name]) == Version(low), (name, pins[name], low)
