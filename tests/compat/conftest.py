"""The compatibility smoke's browser: Debian's chromium with tests/browser's flags (never a
downloaded browser)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from ._kit import served


@pytest.fixture(scope="session")
def browser_type_launch_args(browser_type_launch_args):
    if not Path(served.CHROMIUM).exists():
        msg = f"{served.CHROMIUM} missing: tests/run.sh installs Debian's chromium (as root)"
        if os.environ.get("CI"):
            pytest.fail(msg)  # in CI a missing browser is a broken install step, not a skip
        pytest.skip(msg)
    return {**browser_type_launch_args, "executable_path": served.CHROMIUM, "args": served.CHROMIUM_ARGS}
