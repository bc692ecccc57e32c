"""patches/panes.py: panes whose wrapping layout is made when first asked for, and the figures'
pane without Panel's walk over their models.
"""

import pytest

pytest.importorskip("panel")
from .._helpers import _document_json, _opened  # noqa: E402


def _layout_values(pane):
    """The parameters of ``pane.layout`` (a Row holding the pane), but its name and objects."""
    import panel as pn

    layout = pane.layout
    assert type(layout) is pn.Row and layout.objects == [pane]
    return {k: v for k, v in layout.param.values().items() if k not in ("name", "objects")}


def test_panes_make_their_layout_when_first_asked_with_panels_parameters():
    """panes.py: each pane's wrapping layout (``pane.layout``) is made when first read, with
    the parameters Panel's own pane gives it: made with size parameters, after changes of
    them before it is read, and after changes once it has been read."""
    import panel as pn
    from bokeh.plotting import figure

    from rpam_explorer.patches import panes

    for name, obj in (("HTML", "<p>x</p>"), ("Markdown", "*x*"), ("Alert", "x"), ("Bokeh", None)):
        ours_cls, panels_cls = getattr(panes, name), getattr(pn.pane, name)
        for params in ({}, dict(width=120, height=40, margin=(1, 2, 3, 4)),
                       dict(sizing_mode="stretch_width", visible=False, margin=(0, 10))):
            pair = [c(figure() if obj is None else obj, **params) for c in (ours_cls, panels_cls)]
            ours, panels = pair
            assert isinstance(ours, panels_cls) and isinstance(ours.__dict__["_rpam_layout"], panes._Later)
            assert _layout_values(ours) == _layout_values(panels), (name, params)
            pair = [c(figure() if obj is None else obj, **params) for c in (ours_cls, panels_cls)]
            for p in pair:  # changed before the layout is read
                p.param.update(width=200, height=60, visible=False, margin=5)
                p.min_width = 50
            assert _layout_values(pair[0]) == _layout_values(pair[1]), (name, params)
            for p in pair:  # and after
                p.param.update(width=None, height=30, visible=True, sizing_mode="stretch_width")
            assert _layout_values(pair[0]) == _layout_values(pair[1]), (name, params)
            assert pair[0][0] is pair[0]  # indexed as Panel's pane is, through its layout


def test_a_sessions_panes_make_no_layout_and_the_document_is_panels(monkeypatch):
    """A session opened makes none of its panes' wrapping layouts (every pane of the
    explorer is one of panes.py's), and its document is the same, model for model, as
    with Panel's own panes."""
    import panel as pn
    from panel.pane.base import PaneBase

    from rpam_explorer.patches import panes

    ex, doc = _opened()
    shown = ex.__panel__().select(PaneBase)
    assert len(shown) >= 10
    for pane in shown:
        assert isinstance(pane, panes.LayoutWhenAsked), type(pane)
        assert isinstance(pane.__dict__["_rpam_layout"], panes._Later), pane
    ours = _document_json(doc)
    for name in ("HTML", "Markdown", "Alert", "Bokeh"):
        monkeypatch.setattr(panes, name, getattr(pn.pane, name))
    monkeypatch.setattr(panes, "Figure", pn.pane.Bokeh)
    assert _document_json() == ours
