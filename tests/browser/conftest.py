"""The served explorer (started as the README and the Dockerfile start it) and a headless
Chromium from Debian's package, never a downloaded browser."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import pytest


def _load_served():
    path = Path(__file__).with_name("served.py")
    spec = importlib.util.spec_from_file_location("rpam_browser_served", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


served = _load_served()
CHROMIUM, CHROMIUM_ARGS, ARTIFACTS = served.CHROMIUM, served.CHROMIUM_ARGS, served.ARTIFACTS


@pytest.fixture(scope="session")
def server():
    s = served.start_server()
    yield s
    served.stop_server(s)


@pytest.fixture(scope="session")
def browser_type_launch_args(browser_type_launch_args):
    if not Path(CHROMIUM).exists():
        msg = f"{CHROMIUM} missing: tests/run.sh installs Debian's chromium (as root)"
        if os.environ.get("CI"):
            pytest.fail(msg)  # in CI a missing browser is a broken install step, not a skip
        pytest.skip(msg)
    return {**browser_type_launch_args, "executable_path": CHROMIUM, "args": CHROMIUM_ARGS}


@pytest.fixture(scope="session")
def browser_context_args(browser_context_args):
    return {**browser_context_args, "viewport": {"width": 1500, "height": 1100},
            "accept_downloads": True}


@pytest.fixture
def artifacts():
    ARTIFACTS.mkdir(exist_ok=True)
    return ARTIFACTS
