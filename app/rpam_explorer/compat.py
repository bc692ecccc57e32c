"""The versions of Panel, Bokeh, param and HoloViews the explorer supports, in one place.

:data:`SUPPORTED` is data: one edit changes the window everywhere (the serve commands,
``Explorer()``, the message and its pip command). Outside it (an environment that forced
other versions), :func:`check` raises :class:`UnsupportedVersions` with one line: which
versions are installed, which are supported, and the pip command that fixes it; the serve
commands print it and exit with status 2.
"""

from __future__ import annotations

import importlib.metadata
import re

#: {distribution: (lowest supported, first unsupported)}; None: no upper bound.
SUPPORTED = {
    "panel": ("1.8.0", "2"),
    "bokeh": ("3.7.1", "4"),  # 3.7.0: bokeh#14429, a tab built later fails in BokehJS (fixed by #14430)
    "param": ("2.1", None),
    "holoviews": ("1.19", None),
}
#: The ones whose version is checked before the explorer starts (the others: pip's ranges).
CHECKED = ("panel", "bokeh")


class UnsupportedVersions(RuntimeError):
    """Panel or Bokeh outside :data:`SUPPORTED`; the message is one line."""


def _release(version):
    """The numeric release of a version string, as a tuple ("1.9.6rc1" -> (1, 9, 6))."""
    m = re.match(r"\d+(?:\.\d+)*", version.strip())
    return tuple(int(x) for x in m.group(0).split(".")) if m else ()


def _pad(t, n=3):
    return t + (0,) * (n - len(t))


def supported(name, version):
    """True when ``version`` of ``name`` lies in its :data:`SUPPORTED` window."""
    low, high = SUPPORTED[name]
    v = _pad(_release(version))
    return v >= _pad(_release(low)) and (high is None or v < _pad(_release(high)))


def spec(name):
    """``name``'s window as a pip requirement, e.g. ``panel>=1.8.0,<2``."""
    low, high = SUPPORTED[name]
    return f"{name}>={low}" + (f",<{high}" if high else "")


def installed(names=CHECKED):
    """{name: installed version, or None if it is not installed}."""
    out = {}
    for name in names:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def problem(versions=None):
    """The one-line message for the installed (or given) versions, or None when all are in range."""
    versions = installed() if versions is None else versions
    bad = [n for n, v in versions.items() if v is None or not supported(n, v)]
    if not bad:
        return None
    have = ", ".join(f"{n.capitalize()} {v or '(not installed)'}" for n, v in versions.items())
    want = ", ".join(f"{n.capitalize()} {spec(n)[len(n):]}" for n in versions)
    fix = " ".join(f'"{spec(n)}"' for n in versions)
    return f"the explorer supports {want}; installed: {have}. Fix: pip install {fix}"


_ok = []


def check(versions=None):
    """Raise :class:`UnsupportedVersions` (one line) when Panel or Bokeh is out of range (the
    installed versions are read once per process)."""
    if versions is None and _ok:
        return
    message = problem(versions)
    if message is not None:
        raise UnsupportedVersions(message)
    if versions is None:
        _ok.append(True)
