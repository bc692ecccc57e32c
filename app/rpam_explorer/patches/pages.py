"""The page of a kept session rendered once, not once per browser that opens it.

With ``--reuse-sessions`` (serving.REUSE_SESSIONS) Panel renders every page from the one
session it keeps per process (``panel.io.server.DocHandler.get``): for each GET it walks
every model of that session's document to point its stylesheets at this server
(``patch_model_css``), collects the document's scripts and stylesheets
(``bundle_resources``) and renders the page's template, about 20 ms of the server's time per
student (7 % of it when a class opens the link, py-spy; docs/deployment.md, Capacity). For
the same kept session the page comes out the same each time but for three things: the new
session's token (its id, and the query arguments the session is built from), the ids of the
roots' ``<div>`` elements and the id of one ``<script>``, which Bokeh makes up anew per render
and which only have to be unique within the page.

So the page of a kept session is rendered by Panel once and kept, and later GETs of the same
page get it with their own token in place of the first one's. It is rendered again whenever
anything it depends on may have changed: a different session, title, template or template
variables, resources, relative path of the request, theme or loading spinner, other roots, or
other models in the document (their number or their classes: the scripts and stylesheets a
page loads depend on the classes of its models). The kept session's own page (which carries
that session's token) and any page whose token is not found exactly once in what Panel
rendered go through Panel's code every time. tests/app/test_serve.py checks that pages
served with and without it are the same but for those ids and the token, and that each page
builds its own session from its own query arguments.
"""

from __future__ import annotations

import weakref

_MARK = "_rpam_kept_pages"
#: Pages kept at most (per process); more, and all are dropped (a new one is rendered).
MAX_KEPT = 16


def keep_pages():
    """Install the cache on Panel's page renderer (idempotent); returns True once in place."""
    from panel.io import server

    original = server.server_html_page_for_session
    if getattr(original, _MARK, False):
        return True
    kept = {}

    def server_html_page_for_session(session, resources, title, token=None, **kwargs):
        if token is None or token == session.token:  # the kept session's own page
            return original(session, resources, title, token=token, **kwargs)
        key = _key(session, resources, title, kwargs)
        hit = kept.get(key)
        if hit is not None:
            ref, page, old = hit
            if ref() is session:
                return page.replace(old, token)
        page = original(session, resources, title, token=token, **kwargs)
        if page.count(token) == 1:
            if len(kept) >= MAX_KEPT:
                kept.clear()
            kept[key] = (weakref.ref(session), page, token)
        return page

    setattr(server_html_page_for_session, _MARK, True)
    server_html_page_for_session.__wrapped__ = original
    server_html_page_for_session.__doc__ = original.__doc__
    server.server_html_page_for_session = server_html_page_for_session
    return True


def _key(session, resources, title, kwargs):
    from panel.config import config
    from panel.io.state import state

    doc = session.document
    variables = kwargs.get("template_variables") or {}
    return (id(session), title, id(kwargs.get("template")), repr(sorted(variables.items(), key=repr)),
            resources.mode, getattr(resources, "root_url", None), getattr(resources, "absolute", None),
            state.rel_path, config.theme, config.global_loading_spinner, config.loading_spinner,
            tuple(r.id for r in doc.roots), len(doc.models), frozenset(type(m) for m in doc.models))


def uninstall():
    """Panel's own page renderer back (for the tests that compare the two)."""
    from panel.io import server

    original = getattr(server.server_html_page_for_session, "__wrapped__", None)
    if getattr(server.server_html_page_for_session, _MARK, False) and original is not None:
        server.server_html_page_for_session = original
