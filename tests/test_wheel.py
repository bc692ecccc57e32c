"""rpam as a user installs it: the wheel built from the source (as the Dockerfile's first
stage builds it), installed into a fresh virtual environment (not editable), and run from a
working directory outside the checkout: ``rpam solve``, ``rpam reproduce table1`` and
``rpam explore`` answering /liveness and serving its page.

The environment sees this machine's site-packages (``--system-site-packages``) for the
dependencies, so the test needs no index; rpam itself is the wheel's, installed into the
environment, which is checked (rpam.__file__ and rpam_explorer.__file__ are under it)."""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
import zipfile
from pathlib import Path

import numpy as np
import pytest

import rpam

ROOT = Path(__file__).resolve().parents[1]
#: What the wheel is built from: what the Dockerfile's build stage copies.
SOURCES = ("pyproject.toml", "README.md", "LICENSE", "rpam", "app")
SETTINGS = ("RPAM_PORT", "RPAM_ADDRESS", "RPAM_ALLOW_ORIGIN", "RPAM_ALLOW_ANY_ORIGIN", "RPAM_NUM_PROCS",
            "BOKEH_ALLOW_WS_ORIGIN", "PYTHONPATH", "PYTHONMALLOC")

pytestmark = pytest.mark.wheel


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("wheel")


@pytest.fixture(scope="module")
def wheel(work):
    """``pip wheel --no-deps . -w dist`` in a copy of the sources (nothing built in the checkout)."""
    src = work / "src"
    src.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info", "build", "dist")
    for name in SOURCES:
        (shutil.copytree if (ROOT / name).is_dir() else shutil.copy2)(ROOT / name, src / name, **(
            {"ignore": ignore} if (ROOT / name).is_dir() else {}))
    p = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--disable-pip-version-check",
                        ".", "-w", str(work / "dist")], cwd=src, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    (whl,) = (work / "dist").glob("rpam-*.whl")
    return whl


@pytest.fixture(scope="module")
def venv(work, wheel):
    """A fresh virtual environment with the wheel installed (its dependencies from this machine)."""
    env_dir = work / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(env_dir)], check=True, timeout=120)
    p = subprocess.run([str(env_dir / "bin" / "python"), "-m", "pip", "install", "--no-deps", "--force-reinstall",
                        "--disable-pip-version-check", "--no-index", str(wheel)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    return env_dir


@pytest.fixture(scope="module")
def outside(work):
    """A working directory outside the checkout, with nothing in it."""
    d = work / "cwd"
    d.mkdir()
    return d


def clean_env(venv):
    env = {k: v for k, v in os.environ.items() if k not in SETTINGS}
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    env["VIRTUAL_ENV"] = str(venv)
    return env


def in_venv(venv, *args, cwd, timeout=300):
    return subprocess.run([*args], cwd=cwd, env=clean_env(venv), capture_output=True, text=True, timeout=timeout)


def test_the_wheel_holds_rpam_the_explorer_and_their_data(wheel):
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        entry_points = z.read(next(n for n in names if n.endswith(".dist-info/entry_points.txt"))).decode()
        metadata = z.read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
    for name in ("rpam/__init__.py", "rpam/_cli/explore.py", "rpam/_teaching/tours.toml",
                 "rpam/_solving/presets.toml", "rpam/py.typed", "rpam_explorer/__init__.py"):
        assert name in names, name
    # every module and data file of rpam and of the explorer in the checkout, in every
    # subpackage (modules added later too), is in the wheel
    for top, folder in (("rpam", ROOT / "rpam"), ("rpam_explorer", ROOT / "app" / "rpam_explorer")):
        for path in folder.rglob("*"):
            if path.suffix in (".py", ".toml") and "__pycache__" not in path.parts:
                assert f"{top}/{path.relative_to(folder).as_posix()}" in names, path
    assert {n.split("/")[0] for n in names} == {"rpam", "rpam_explorer", wheel.name.split("-py3")[0] + ".dist-info"}
    assert "rpam = rpam._cli.main:main" in entry_points
    assert "Provides-Extra: app" in metadata


def test_what_runs_is_the_installed_wheel(venv, outside):
    code = ("import json, rpam, rpam_explorer, rpam_explorer.serving as s\n"
            "print(json.dumps([rpam.__file__, rpam_explorer.__file__, str(s.APP)]))")
    p = in_venv(venv, str(venv / "bin" / "python"), "-c", code, cwd=outside)
    assert p.returncode == 0, p.stderr
    rpam_file, explorer_file, app = json.loads(p.stdout)
    site = (venv / "lib").resolve()
    for f in (rpam_file, explorer_file, app):
        assert Path(f).resolve().is_relative_to(site), f
    assert Path(app).is_file() and Path(app).name == "app.py"


def test_rpam_solve_and_reproduce_from_the_wheel(venv, outside):
    p = in_venv(venv, str(venv / "bin" / "rpam"), "solve", "revised-double-shearing", "--phi", "35", "--h", "2",
                "-o", "r.csv", cwd=outside)
    assert p.returncode == 0, p.stderr
    _, cols = rpam.read_csv(outside / "r.csv")
    expect = rpam.solve("revised-double-shearing", phi=35, h=2)
    assert np.array_equal(cols["theta_T_deg"], expect.theta_T) and np.array_equal(cols["t_s"], expect.t)
    p = in_venv(venv, str(venv / "bin" / "rpam"), "reproduce", "table1", "--out", "D", cwd=outside)
    assert p.returncode == 0, p.stderr
    assert any((outside / "D").glob("*.csv")), sorted(os.listdir(outside / "D"))


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def get(url, timeout):
    with urllib.request.urlopen(url, timeout=timeout) as r:
        return r.status, r.read().decode(errors="replace")


def test_rpam_explore_from_the_wheel_serves_the_page_and_liveness(venv, outside):
    port = free_port()
    log_path = outside / "explore.log"
    with open(log_path, "w") as log:
        proc = subprocess.Popen([str(venv / "bin" / "rpam"), "explore", "--port", str(port)], cwd=outside,
                                env=dict(clean_env(venv), PYTHONUNBUFFERED="1"), stdout=log,
                                stderr=subprocess.STDOUT)
    try:
        url = f"http://127.0.0.1:{port}/"
        deadline = time.monotonic() + 90
        while True:
            assert proc.poll() is None, log_path.read_text()
            try:
                if get(url + "liveness", 2)[0] == 200:
                    break
            except OSError:
                assert time.monotonic() < deadline, "no /liveness: " + log_path.read_text()
                time.sleep(0.3)
        status, page = get(url, 120)
        assert status == 200 and "<title>rpam explorer</title>" in page
        assert "static/js/bokeh.min.js" in page and "docs_json" in page  # the session's Bokeh document
        assert get(url + "liveness", 10)[0] == 200
        if sys.platform.startswith("linux") and os.confstr("CS_GNU_LIBC_VERSION").startswith("glibc"):
            # the same process (exec'd, not forked) runs with glibc's malloc, as python -m app.serve
            assert b"PYTHONMALLOC=malloc" in Path(f"/proc/{proc.pid}/environ").read_bytes().split(b"\0")
            assert Path(f"/proc/{proc.pid}/cmdline").read_bytes().split(b"\0")[1] == str(venv / "bin" / "rpam").encode()
    finally:
        proc.terminate()
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
    log = log_path.read_text()
    assert "Traceback" not in log and "Error running application handler" not in log, log
    assert f"Bokeh app running at: http://127.0.0.1:{port}/" in log
