"""The explorer inline in a notebook, offline: its stylesheets from the Jupyter server.

Panel writes each component's stylesheet URLs from the document's ``dist_url`` template
variable when it builds the component's Bokeh model, and falls back to its CDN when the
variable is unset (offline.py does the same for the served explorer). In a notebook Panel
renders into a fresh Document of its own and never sets the variable (Panel 1.9.6:
``render_model`` would, but only for ``resources='server'``, which a notebook never
passes), so with no network the explorer's tabs, messages and widgets were unstyled even
with ``PANEL_INLINE=1`` (tests/browser/test_jupyter.py saw the refused requests). Panel's
Jupyter server extension (installed and enabled with Panel) serves the same files under
``/panel-preview/static/extensions/panel/``; when the notebook asks for inline resources
(``PANEL_INLINE=1``, ``pn.extension(inline=True)``: no network), the explorer's document
gets that address before any of its models is built, and every model built later (a tab
shown for the first time) uses it too. Online (no inline), the CDN is kept: it also works
where that server extension is missing (VS Code, Colab).
"""

from __future__ import annotations

import panel as pn

#: Where Panel's Jupyter server extension serves Panel's dist folder.
JUPYTER_DIST = "/panel-preview/static/extensions/panel/"


def pin_notebook_resources(doc):
    """Point ``doc``'s stylesheets at the Jupyter server when resources are inline (where the
    patch is in use: patches.active("notebook"))."""
    from . import active

    if doc is not None and pn.config.inline and active("notebook"):
        doc._template_variables.setdefault("dist_url", JUPYTER_DIST)


class ExplorerTabs(pn.Tabs):
    """The explorer's tabs; rendered in a notebook, they first pin its document's
    stylesheets (:func:`pin_notebook_resources`). Served, nothing changes (the server never
    calls ``_render_model``; offline.py pins the served document)."""

    def _render_model(self, doc=None, comm=None):
        pin_notebook_resources(doc)
        return super()._render_model(doc, comm)
