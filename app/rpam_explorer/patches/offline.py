"""Keep every stylesheet on this server, also when many sessions open at once.

Panel writes a component's stylesheet URLs when it builds the component's Bokeh model,
from the document's ``dist_url`` template variable, and falls back to its CDN when that
variable is not set yet; it sets the variable, and patches the URLs already written, only
when it renders the session's HTML page. Measured here: with ten sessions opening at once
(benchmarks/load.py), some pages then asked cdn.holoviz.org for theme and widget
stylesheets (loading.css, default.css, native.css, button.css, ...), which fails offline.
The explorer is always served with its resources from this server, so the variable can be
set, to the value Panel would give it, before any model of the session is built.
"""

from __future__ import annotations


def pin_local_resources(doc=None):
    """Set the session document's ``dist_url`` to this server's Panel assets (idempotent);
    nothing where the patch is not in use (patches.active("offline"))."""
    import panel as pn
    from panel.io import resources

    from . import active

    if not active("offline"):
        return None
    doc = doc if doc is not None else pn.state.curdoc
    if doc is None:
        return None
    rel = pn.state.rel_path
    dist = f"{rel}/{resources.LOCAL_DIST}" if rel else resources.LOCAL_DIST
    doc._template_variables.setdefault("dist_url", dist)
    resources.RESOURCE_MODE = "server"  # global_css(): this server's paths, not the CDN's
    return doc._template_variables["dist_url"]
