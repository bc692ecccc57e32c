"""The one way the explorer is served: the ``panel serve`` argv, used by the README's
command (``python -m app.serve`` from the repository root, or ``python app/serve.py``),
the Dockerfile and the tests.

Environment (all optional):
  RPAM_PORT            port (default 5006)
  RPAM_ADDRESS         address to bind (default 127.0.0.1; the Docker image sets 0.0.0.0)
  RPAM_ALLOW_ORIGIN    allowed websocket origin(s), comma-separated host[:port]
                       (default localhost:PORT and 127.0.0.1:PORT)
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

#: The served script.
APP = Path(__file__).resolve().parents[1] / "app.py"
#: Liveness endpoint (``--liveness``): answers 200 while the server is up.
LIVENESS = "liveness"


def argv(port=None, address=None, allow_origin=None, extra=()):
    """The ``panel serve`` command line (a list), with every option the explorer needs."""
    port = int(port if port is not None else os.environ.get("RPAM_PORT", 5006))
    address = address or os.environ.get("RPAM_ADDRESS", "127.0.0.1")
    origins = allow_origin or os.environ.get("RPAM_ALLOW_ORIGIN") or f"localhost:{port},127.0.0.1:{port}"
    if isinstance(origins, str):
        origins = [o.strip() for o in origins.split(",") if o.strip()]
    cmd = ["panel", "serve", str(APP), "--address", address, "--port", str(port)]
    for o in origins:
        cmd += ["--allow-websocket-origin", o]
    cmd += [
        "--liveness", "--liveness-endpoint", LIVENESS,
        # the page at "/" (not only /app), and no CDN: every script and style from this server
        "--index", "app",
        "--num-procs", "1",
        "--check-unused-sessions", "5000", "--unused-session-lifetime", "15000",
    ]
    return cmd + list(extra)


def main(args=None):
    """Apply the TCP_NODELAY hook to this process, then run ``panel serve`` in it."""
    from .nodelay import apply_nodelay

    apply_nodelay()
    os.environ.setdefault("BOKEH_RESOURCES", "server")  # scripts and styles from this server, no CDN
    cmd = argv() if args is None else args
    from panel.command import main as panel_main

    sys.argv = cmd
    return panel_main()
