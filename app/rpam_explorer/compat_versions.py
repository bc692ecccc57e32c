"""The explorer's own code on every Panel and Bokeh of its supported window: the few places
where the public API differs between them, each a switch on what the installed library has
(not on its version number), in one module.

- A widget's text: ``label`` since Panel 1.9.0 (``name`` is then a deprecated alias, to be
  removed in 2.0); ``name`` before (Panel 1.8 has no ``label`` parameter on its widgets:
  ``Button(label=...)`` is a TypeError there). :func:`label` gives the keyword of the
  installed Panel.
- A button's colour: ``color`` since Panel 1.9.0 (``button_type`` then a deprecated alias,
  to be removed in 2.0); ``button_type`` before (Panel 1.8: ``Button(color=...)`` and
  ``FileDownload(color=...)`` are a TypeError). :func:`button_color` gives the keyword.
- Bokeh's ``perform_error_diagnostics`` setting (BOKEH_PERFORM_ERROR_DIAGNOSTICS) came in
  Bokeh 3.9.0; Bokeh 3.7 and 3.8 have no such setting (and always check a callback's
  signature). :func:`bokeh_setting` gives a setting, or None where the installed Bokeh has
  none.
"""

from __future__ import annotations

import panel as pn

#: The keyword of a Panel widget's text: "label" (Panel >= 1.9) or "name" (Panel 1.8).
LABEL = "label" if "label" in pn.widgets.Button.param else "name"


def label(text):
    """``{"label": text}`` on Panel >= 1.9, ``{"name": text}`` on 1.8: a widget's text, as
    ``pn.widgets.Button(**label("Fit"), ...)``."""
    return {LABEL: text}


#: The keyword of a Panel button's colour: "color" (Panel >= 1.9) or "button_type" (1.8).
COLOR = "color" if "color" in pn.widgets.Button.param else "button_type"


def button_color(name):
    """``{"color": name}`` on Panel >= 1.9, ``{"button_type": name}`` on 1.8 (Button,
    Toggle, FileDownload: "default", "primary", ...)."""
    return {COLOR: name}


def bokeh_setting(name):
    """Bokeh's setting ``name`` (``bokeh.settings.settings.<name>``), or None where the
    installed Bokeh has no such setting (``perform_error_diagnostics`` before Bokeh 3.9)."""
    from bokeh.settings import settings

    return getattr(settings, name, None)
