"""Start and stop the served explorer the way the README and the Dockerfile start it
(``python -m app.serve``, the one serve module), on a free port. Used by the browser tests'
conftest and by tests/app/test_serve.py (loaded by path, under a name of its own)."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
APP = ROOT / "app"
ARTIFACTS = ROOT / "test-artifacts"
CHROMIUM = os.environ.get("RPAM_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]

if str(APP) not in sys.path:
    sys.path.insert(0, str(APP))


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    def __init__(self, proc, port, log_path):
        self.proc, self.port, self.log_path = proc, port, log_path
        self.url = f"http://127.0.0.1:{port}/"

    def log(self):
        return Path(self.log_path).read_text(errors="replace")


def start_server(port=None, env=None):
    """``python -m app.serve`` (the README's and the Dockerfile's command) in a subprocess on a
    free port; returns once /liveness answers."""
    port = port or free_port()
    ARTIFACTS.mkdir(exist_ok=True)
    log_path = ARTIFACTS / f"server-{port}.log"
    e = dict(os.environ, RPAM_PORT=str(port), PYTHONUNBUFFERED="1", **(env or {}))
    fh = open(log_path, "w")
    proc = subprocess.Popen([sys.executable, "-m", "app.serve"], cwd=ROOT, env=e,
                            stdout=fh, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"server exited: {log_path.read_text()}")
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/liveness", timeout=2) as r:
                if r.status == 200:
                    return Server(proc, port, log_path)
        except OSError:
            time.sleep(0.3)
    proc.kill()
    raise RuntimeError(f"server did not come up: {log_path.read_text()}")


def stop_server(server):
    server.proc.terminate()
    try:
        server.proc.wait(10)
    except subprocess.TimeoutExpired:
        server.proc.kill()
        server.proc.wait(5)
