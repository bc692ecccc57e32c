"""Panel's ``/components/<module>/...`` route guarded: it would import any module a URL names."""

from __future__ import annotations

import sys


def guard_component_route():
    """Panel's ``/components/<module>/...`` route imports the module the URL names before it
    checks anything: any client could make the server import (run) any importable module,
    app/app.py included. The explorer's pages never use the route; refuse it for a module
    not already loaded (idempotent)."""
    from panel.io.server import ComponentResourceHandler
    from tornado.web import HTTPError

    original = ComponentResourceHandler.parse_url_path
    if getattr(original, "_rpam_guarded", False):
        return

    def parse_url_path(self, path):
        if path.split("/", 1)[0] not in sys.modules:
            raise HTTPError(404, "Module not found")
        return original(self, path)

    parse_url_path._rpam_guarded = True
    ComponentResourceHandler.parse_url_path = parse_url_path
