"""How the explorer is served: the one argv (README, Dockerfile, tests), the TCP_NODELAY
hook, and the Dockerfile's required items (no Docker engine runs here)."""

import re
import shlex
import subprocess
import sys
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "app"))
pytest.importorskip("panel")

from rpam_explorer import serving  # noqa: E402
from rpam_explorer.nodelay import apply_nodelay, is_applied  # noqa: E402


def test_argv_serves_the_app_with_liveness_and_origins(monkeypatch):
    monkeypatch.delenv("RPAM_ALLOW_ORIGIN", raising=False)
    monkeypatch.delenv("RPAM_ADDRESS", raising=False)
    cmd = serving.argv(port=5123)
    assert cmd[:3] == ["panel", "serve", str(ROOT / "app" / "app.py")]
    assert Path(cmd[2]).exists()
    assert "--liveness" in cmd and cmd[cmd.index("--liveness-endpoint") + 1] == "liveness"
    assert cmd[cmd.index("--port") + 1] == "5123"
    assert cmd[cmd.index("--address") + 1] == "127.0.0.1"
    origins = [cmd[k + 1] for k, a in enumerate(cmd) if a == "--allow-websocket-origin"]
    assert origins == ["localhost:5123", "127.0.0.1:5123"]
    monkeypatch.setenv("RPAM_ALLOW_ORIGIN", "example.org:8080, other.net")
    monkeypatch.setenv("RPAM_ADDRESS", "0.0.0.0")
    cmd = serving.argv(port=5006)
    assert cmd[cmd.index("--address") + 1] == "0.0.0.0"
    origins = [cmd[k + 1] for k, a in enumerate(cmd) if a == "--allow-websocket-origin"]
    assert origins == ["example.org:8080", "other.net"]


def test_main_applies_the_nodelay_hook_before_serving(monkeypatch):
    import panel.command

    seen = {}

    def fake_main():
        seen["argv"] = list(sys.argv)
        seen["nodelay"] = is_applied()
        return 0

    monkeypatch.setattr(panel.command, "main", fake_main)
    monkeypatch.setattr(sys, "argv", list(sys.argv))
    assert serving.main(serving.argv(port=5999)) == 0
    assert seen["nodelay"] and seen["argv"][:2] == ["panel", "serve"]


def test_nodelay_hook_is_idempotent_and_wraps_bokehs_handler():
    from bokeh.server.views.ws import WSHandler
    from panel.io.server import WSHandler as PanelWSHandler

    assert apply_nodelay()
    hooked = WSHandler.open
    assert apply_nodelay() and WSHandler.open is hooked  # wrapped once
    assert "set_nodelay" in hooked.__code__.co_names
    assert issubclass(PanelWSHandler, WSHandler)  # Panel's handler calls Bokeh's open


def test_dockerfile_has_what_the_issue_requires():
    text = (ROOT / "Dockerfile").read_text()
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    assert re.match(r"FROM python:3\.\d+-slim$", lines[0])
    assert re.search(r"^RUN useradd .*\brpam\b", text, re.M)
    assert re.search(r"^USER rpam$", text, re.M)
    assert re.search(r'^RUN pip install "\.\[app\]"$', text, re.M)
    assert "RPAM_ADDRESS=0.0.0.0" in text and "RPAM_ALLOW_ORIGIN=" in text
    assert re.search(r"^HEALTHCHECK .*", text, re.M) and "/liveness" in text
    assert re.search(r'^CMD \["python", "-m", "app.serve"\]$', text, re.M)
    assert re.search(r"^EXPOSE 5006$", text, re.M)
    # what the image copies exists, and the serve entry it runs is the tests' one
    for m in re.finditer(r"^COPY (.+) \S+$", text, re.M):
        for src in shlex.split(m.group(1)):
            assert (ROOT / src).exists(), src
    ignore = (ROOT / ".dockerignore").read_text().split()
    assert ".git" in ignore and "test-artifacts" in ignore


@pytest.mark.server
def test_served_app_answers_page_and_liveness():
    import importlib.util

    spec = importlib.util.spec_from_file_location("rpam_browser_served", ROOT / "tests" / "browser" / "served.py")
    served = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(served)
    s = served.start_server()
    try:
        with urllib.request.urlopen(s.url + "liveness", timeout=10) as r:
            assert r.status == 200
        with urllib.request.urlopen(s.url, timeout=60) as r:
            assert r.status == 200 and b"bokeh" in r.read()
    finally:
        served.stop_server(s)
