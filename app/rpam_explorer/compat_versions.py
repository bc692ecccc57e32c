"""The explorer's own code on every Panel and Bokeh of its supported window: the few places
where the public API differs between them, each a switch on what the installed library has
(not on its version number), in one module.

- A widget's text: ``label`` since Panel 1.9.0 (``name`` is then a deprecated alias, to be
  removed in 2.0); ``name`` before (Panel 1.8 has no ``label`` parameter on its widgets:
  ``Button(label=...)`` is a TypeError there). :func:`label` gives the keyword of the
  installed Panel.
"""

from __future__ import annotations

import panel as pn

#: The keyword of a Panel widget's text: "label" (Panel >= 1.9) or "name" (Panel 1.8).
LABEL = "label" if "label" in pn.widgets.Button.param else "name"


def label(text):
    """``{"label": text}`` on Panel >= 1.9, ``{"name": text}`` on 1.8: a widget's text, as
    ``pn.widgets.Button(**label("Fit"), ...)``."""
    return {LABEL: text}
