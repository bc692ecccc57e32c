"""The deployment's lock (constraints.txt, made by ``python tools/lock.py``) and the Panel and
Bokeh versions every patch was checked on (PATCHES in app/rpam_explorer/patches/__init__.py):
the suite runs on the lock (tests/run.sh installs with it), and when the installed Panel or
Bokeh is not the locked one, or the lock moved on from the versions the patches were checked
on, these tests fail and name what to re-check."""

from __future__ import annotations

import importlib
import importlib.metadata
import importlib.util
import re
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
LOCK = ROOT / "constraints.txt"
sys.path.insert(0, str(ROOT / "app"))
pytest.importorskip("panel")

from rpam_explorer.patches import PATCHES  # noqa: E402

PATCHES_DIR = ROOT / "app" / "rpam_explorer" / "patches"


def pins(path=None):
    """{normalised name: version} of a ``name==version`` constraints file (default: the lock)."""
    path = Path(path or LOCK)
    out = {}
    for line in path.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, sep, version = line.partition("==")
            assert sep and version, f"{path.name}: not a pin: {line!r}"
            out[re.sub(r"[-_.]+", "-", name).lower()] = version
    return out


def recheck(rows, library, version):
    k = ("Panel", "Bokeh").index(library)
    return "\n".join(f"  - {p.name} ({p.where}): {p.works_around}; checked on {library} "
                     f"{', '.join(pair[k] for pair in p.checked_on)}, re-run {', '.join(p.tests)}"
                     for p in rows if version not in {pair[k] for pair in p.checked_on})


def test_the_lock_says_how_it_is_made_and_pins_the_apps_whole_closure():
    text = LOCK.read_text()
    assert "python tools/lock.py" in text.split("\n\n")[0]  # the one command, in the header
    locked = pins()
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    # the extras a deployment installs (tools/lock.py EXTRAS): the explorer's, PostgreSQL's
    deployed = project["optional-dependencies"]["app"] + project["optional-dependencies"]["postgres"]
    for req in project["dependencies"] + deployed:
        name = re.sub(r"[-_.]+", "-", re.match(r"[A-Za-z0-9._-]+", req).group(0)).lower()
        assert name in locked, f"{name} ({req}) is not in constraints.txt: run python tools/lock.py"
    assert "rpam" not in locked
    # the library's own ranges stay open: no pin in pyproject
    assert not any("==" in r for r in project["dependencies"] + deployed)


def test_the_lock_tool_locks_every_extra_a_deployment_installs():
    """tools/lock.py installs what the guides tell a deployment to install with the lock:
    "rpam[app]" (the Dockerfile, the README) and "rpam[app,postgres]" (a class's answers in
    PostgreSQL, docs/guide/teaching.md), so that a new lock keeps psycopg pinned."""
    spec = importlib.util.spec_from_file_location("rpam_tools_lock", ROOT / "tools" / "lock.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    guides = (ROOT / "Dockerfile").read_text() + (ROOT / "docs" / "guide" / "teaching.md").read_text()
    groups = re.findall(r'-c constraints\.txt\s+"[^"\n]*?\[([a-z,]+)\]"', guides)
    assert sorted(groups) == ["app", "app,postgres"], groups  # the Dockerfile's, the guide's
    assert set(tool.EXTRAS) == {e for g in groups for e in g.split(",")}
    names = {re.match(r"[A-Za-z0-9._-]+", r).group(0).lower() for r in tool.requirements()}
    assert {"panel", "bokeh", "psycopg"} <= names


@pytest.mark.parametrize("library", ["Panel", "Bokeh"])
def test_the_installed_version_is_the_locked_one(library):
    locked = pins()[library.lower()]
    installed = importlib.metadata.version(library.lower())
    stale = recheck(PATCHES, library, installed) or f"  (none: all were checked on {library} {installed})"
    assert installed == locked, (
        f"{library} {installed} is installed, the lock (constraints.txt) has {library} {locked}: install with "
        f"pip install -c constraints.txt ... (tests/run.sh does), or lock {installed} (python tools/lock.py) "
        f"and re-check these workarounds on it:\n{stale}")


@pytest.mark.parametrize("library", ["Panel", "Bokeh"])
def test_every_workaround_was_checked_on_the_locked_version(library):
    locked = pins()[library.lower()]
    stale = recheck(PATCHES, library, locked)
    assert not stale, (f"constraints.txt locks {library} {locked}; these workarounds were checked on another "
                       f"{library}: re-run their tests on {locked}, then write {locked} in PATCHES "
                       f"(app/rpam_explorer/patches/__init__.py):\n{stale}")


def test_the_registry_names_real_patches_and_real_tests():
    for p in PATCHES:
        module, _, name = p.where.partition(":")
        module = module if module.startswith("rpam_explorer.") else f"rpam_explorer.patches.{module}"
        assert hasattr(importlib.import_module(module), name), p.where
        assert p.tests and p.upstream and p.touches and p.checked_on, p.name
        for test in p.tests:
            path, _, func = test.partition("::")
            assert (ROOT / path).exists(), test
            assert re.search(rf"^def {re.escape(func)}\(", (ROOT / path).read_text(), re.M), test
    covered = {p.where.split(":")[0] for p in PATCHES}
    modules = {f.stem for f in PATCHES_DIR.glob("*.py") if f.stem != "__init__"}
    assert covered >= modules, modules - covered
