"""Panel's panes with their wrapping layout made when first asked for, not with the pane.

Every Panel pane makes a layout of its own when it is made (``PaneBase.__init__``:
``self.layout = self.default_layout(self, ...)``, a ``Row`` holding the pane) and copies its
size and visibility parameters to it (``_sync_layoutable``), then again on each change of
them. That layout is what the pane shows as when it is displayed on its own
(``pane.servable()``, ``pane.show()``) or indexed (``pane[0]``); a pane placed in another
layout, as every pane of the explorer is, is shown through its own model and its layout is
never used. Making it is about half the cost of making a pane: an HTML pane took 0.80
against 0.43 ms without it (in-process, 40 panes, medians of 10). A session makes 15 panes
when it opens (11 HTML, 3 Bokeh, an Alert); without their layouts its build took 95.6
against 114.1 ms in-process (alternating, medians of 15), and the served session 0.195
against 0.212 s of the server's CPU (30 sessions each, alternating between two servers;
docs/deployment.md, Capacity).

The panes here are Panel's (``HTML``, ``Markdown``, ``Alert``, ``Bokeh``), with one change:
``pane.layout`` is made, and brought up to date with the pane's parameters as Panel's own
sync would have left it, the first time it is read. Until then a change of a size parameter
has no layout to copy to, as nothing can have seen one. What the pane's model is, what is
serialised and how the pane is shown inside a layout are Panel's: tests/app/patches/test_panes.py checks
that each pane's layout, when asked for (before or after changes of its parameters), has the
parameters Panel's would have, and that a session's panes make no layout.
"""

from __future__ import annotations

import panel as pn
from panel.pane.base import PaneBase

from . import active


class _Later:
    """What a pane's ``default_layout(pane, **params)`` gives here: the parameters, kept."""

    __slots__ = ("params",)

    def __init__(self, params):
        self.params = params


class _RowLater(pn.Row):
    """The default layout of the panes here: calling it keeps its parameters (a
    :class:`_Later`) instead of making the Row; :meth:`LayoutWhenAsked.layout` makes it."""

    def __new__(cls, pane, **params):
        return _Later(params)


class LayoutWhenAsked:
    """Mixin for a Panel pane class: its ``layout`` made the first time it is read. Where the
    patch is not in use (patches.active("panes")), making one makes the class's ``_stock``
    pane instead (Panel's own)."""

    def __new__(cls, *args, **kwargs):
        if not active("panes"):
            return cls._stock(*args, **kwargs)  # not an instance of cls: made, not made again
        return super().__new__(cls)

    @property
    def layout(self):
        layout = self.__dict__["_rpam_layout"]
        if isinstance(layout, _Later):
            layout = self.__dict__["_rpam_layout"] = pn.Row(self, **layout.params)
            PaneBase._sync_layoutable(self)
        return layout

    @layout.setter
    def layout(self, value):
        self.__dict__["_rpam_layout"] = value

    def _sync_layoutable(self, *events):
        if isinstance(self.__dict__.get("_rpam_layout"), _Later):
            return  # no layout yet: it is brought up to date when made
        super()._sync_layoutable(*events)


class HTML(LayoutWhenAsked, pn.pane.HTML):
    """Panel's HTML pane, its layout made when first asked for (module docstring)."""

    default_layout = _RowLater
    _stock = pn.pane.HTML


class Markdown(LayoutWhenAsked, pn.pane.Markdown):
    """Panel's Markdown pane, its layout made when first asked for (module docstring)."""

    default_layout = _RowLater
    _stock = pn.pane.Markdown


class Alert(LayoutWhenAsked, pn.pane.Alert):
    """Panel's Alert pane, its layout made when first asked for (module docstring)."""

    default_layout = _RowLater
    _stock = pn.pane.Alert


class Bokeh(LayoutWhenAsked, pn.pane.Bokeh):
    """Panel's Bokeh pane, its layout made when first asked for (module docstring)."""

    default_layout = _RowLater
    _stock = pn.pane.Bokeh


#: The pane of the explorer's figures: :class:`Bokeh`. (Until 2026-12-24 a pane that also
#: skipped Panel's walk over a figure's models for the ids in its CustomJS code, the
#: "figure_pane" patch; measured at 1.9 % of a session's server CPU, the median of five
#: alternating runs of benchmarks/patch_share.py, below the 3 % a speed-only patch must buy,
#: so it was dropped.)
Figure = Bokeh
