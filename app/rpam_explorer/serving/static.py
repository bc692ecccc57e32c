"""How long a browser may keep the served static files (issue 32 item 2: a second visit
reuses what the first fetched).

Bokeh serves BokehJS under ``/static/`` and each extension's files (Panel's) under
``/static/extensions/<name>/`` with tornado's StaticFileHandler, which answers a file asked
for with a version (``?v=...``: Bokeh's scripts carry a hash of their content, Panel's
stylesheets and the lazily loaded FilePond files Panel's version) with
``Cache-Control: max-age=315360000`` (ten years, but neither ``public`` nor ``immutable``,
so a browser asks again when the page is reloaded), and one asked for without a version
with no Cache-Control at all, which leaves the browser to guess how long it stays fresh
(from its Last-Modified), so after an upgrade it could keep an old file.

Here both routes get a subclass of Bokeh's own handler (the same files, the same checks of
the path) that sends, for a versioned request, :data:`VERSIONED` (a year, ``immutable``:
a new version is a new URL), and for any other, :data:`UNVERSIONED` (``no-cache``: the
browser keeps the file but asks each time, and tornado's ETag answers 304 when it has not
changed). They are registered through Bokeh's ``extra_patterns`` (a keyword of its server,
which serving.serve_command passes), which Bokeh routes before its own patterns; the
routes and handler classes are read from ``bokeh.server.urls.toplevel_patterns``, so
nothing of Bokeh is changed. ``panel serve`` run by hand (without serving.main) has
tornado's headers.

What this reaches: every file under ``/static/extensions/`` (Panel's scripts and styles,
its module shim and spinner, FilePond), the files that had no Cache-Control. BokehJS under
``/static/js/`` is answered before these routes by the static route of the application
Panel also serves at ``/`` (``--index app``; Bokeh puts each application's routes before
``extra_patterns``), so it keeps tornado's ``max-age=315360000``: the page asks for it
with its content hash only, so that is safe, only not ``immutable``. The ``/static/``
route here serves what that one does not (nothing, with ``--index``).

The page's icon is the explorer's own (favicon.py), at :data:`ICON_PATH` with its content
hash (:func:`icon_url`), kept like the versioned files. Panel's page links ``./favicon.ico``,
which Bokeh answers (before any of ``extra_patterns``) with no Cache-Control, after
``flush()`` (so with no ETag either): the browser fetched its 15 kB twice on every visit.
A served session names this route instead in its document's ``template_variables`` (Bokeh's
public dict of the page template's variables; Panel's page reads ``app_favicon`` from it),
where the route is there (:data:`routed`: set when :func:`patterns` is handed to a server
of this process).
"""

from __future__ import annotations

#: A year [s], the longest RFC 9111 suggests.
YEAR_S = 365 * 24 * 3600
#: Cache-Control of a file asked for with a version.
VERSIONED = f"public, max-age={YEAR_S}, immutable"
#: Cache-Control of a file asked for without one.
UNVERSIONED = "no-cache"
#: The path of the page's icon (one of its own: Bokeh's /favicon.ico comes first), and its route.
ICON_PATH = "/rpam/favicon.ico"
ICON_ROUTE = r"/rpam/favicon\.ico"
#: Whether this process's server has the icon's route (patterns() was called for it).
routed = [False]
#: Bokeh's static routes, as ``bokeh.server.urls.toplevel_patterns`` names them.
STATIC_ROUTES = (r"/static/extensions/(.*)", r"/static/(.*)")


class CacheHeaders:
    """Mixin for a tornado StaticFileHandler: :data:`VERSIONED` or :data:`UNVERSIONED`."""

    def versioned(self):
        return bool(self.get_query_argument("v", "").strip())

    def get_cache_time(self, path, modified, mime_type):
        # tornado's Expires header then matches the Cache-Control set below
        return YEAR_S if self.versioned() else 0

    def set_extra_headers(self, path):
        super().set_extra_headers(path)
        self.set_header("Cache-Control", VERSIONED if self.versioned() else UNVERSIONED)


def icon_url(rel_path=""):
    """The icon's URL for a page ``rel_path`` away from the server's root (Panel's
    ``pn.state.rel_path``: "" for the page at the root), with its content hash."""
    from .favicon import VERSION

    return f"{rel_path or '.'}{ICON_PATH}?v={VERSION}"


def link_icon(doc):
    """Name the explorer's icon (:func:`icon_url`) as the page's in ``doc``'s template
    variables, where this process's server routes it; Panel's otherwise."""
    import panel as pn

    if routed[0] and doc is not None:
        doc.template_variables["app_favicon"] = icon_url(pn.state.rel_path)


def icon_handler():
    """A tornado handler that answers with favicon.ICO: :data:`VERSIONED` when asked for
    with its hash, else :data:`UNVERSIONED` (tornado adds the ETag, and answers 304 to a
    browser that has it)."""
    from tornado.web import RequestHandler

    from .favicon import ICO, VERSION

    class IconHandler(RequestHandler):
        def get(self):
            self.set_header("Content-Type", "image/x-icon")
            current = self.get_query_argument("v", "") == VERSION
            self.set_header("Cache-Control", VERSIONED if current else UNVERSIONED)
            self.write(ICO)

    IconHandler.__module__ = __name__
    return IconHandler


def patterns():
    """The icon's route (:func:`icon_handler`), and Bokeh's static routes, each with its
    handler class subclassed with :class:`CacheHeaders` and its own arguments (the same dict
    of extension folders, which Bokeh fills as extensions register), for the server's
    ``extra_patterns``. A static route this Bokeh does not have is left out (its files then
    have tornado's headers)."""
    from bokeh.server.urls import toplevel_patterns
    from tornado.web import StaticFileHandler

    routed[0] = True
    out = [(ICON_ROUTE, icon_handler())]
    for route, handler, *rest in toplevel_patterns:
        if route in STATIC_ROUTES and issubclass(handler, StaticFileHandler):
            cached = type(f"Cached{handler.__name__}", (CacheHeaders, handler), {"__module__": __name__})
            out.append((route, cached, *rest))
    return out
