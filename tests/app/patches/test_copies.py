"""patches/copies.py: a session's figures copied from one set made per process."""

import numpy as np
import pytest

import rpam

pytest.importorskip("panel")
from rpam_explorer import Explorer  # noqa: E402
from .._helpers import _document_json, _opened, drawn, ys  # noqa: E402


def _mutables(obj):
    """Every mutable value reachable from ``obj`` through attributes, Bokeh property values
    and containers: {id: value} (models, lists, dicts, sets, arrays and the like)."""
    from bokeh.core.has_props import HasProps
    from bokeh.core.property.singletons import Intrinsic, Undefined
    from bokeh.util.dataclasses import Unspecified

    seen, todo = {}, [obj]
    while todo:
        v = todo.pop()
        if v is Undefined or v is Intrinsic or v is Unspecified:  # Bokeh's singletons
            continue
        if isinstance(v, np.ndarray) and not v.flags.writeable:  # read-only: immutable
            continue
        if isinstance(v, (type(None), bool, int, float, complex, str, bytes, tuple, np.generic)) and not (
                isinstance(v, tuple) and any(not isinstance(x, (int, float, str, type(None))) for x in v)):
            continue
        if id(v) in seen or isinstance(v, type):
            continue
        seen[id(v)] = v
        if isinstance(v, HasProps):
            todo += list(v._property_values.values()) + list(v._unstable_default_values.values())
        elif isinstance(v, dict):
            todo += list(v.keys()) + list(v.values())
        elif isinstance(v, (list, set, frozenset, tuple)):
            todo += list(v)
        elif hasattr(v, "__dict__") and not isinstance(v, np.ndarray):
            todo += list(vars(v).values())
    return seen


def test_a_sessions_figures_are_a_copy_that_shares_nothing_mutable():
    """copies.py: a session's figures are a copy of the process's template; the copy and
    the template, and two copies, share no model, no container and no array; changing a
    copy's data, titles and renderers changes neither the template nor another copy."""
    from rpam_explorer.patches import copies
    from rpam_explorer.views.plots import Figures

    a, b = Figures.copied(), Figures.copied()
    template = copies.template(Figures.__qualname__)
    assert type(a) is type(template) is Figures and a is not template
    ma, mb, mt = _mutables(a), _mutables(b), _mutables(template)
    assert len(ma) == len(mb) == len(mt) > 400
    assert not (set(ma) & set(mt)) and not (set(ma) & set(mb))
    ids = lambda f: {m.id for m in f.theta.references() | f.dev.references() | f.strain.references()}  # noqa: E731
    assert not (ids(a) & ids(template)) and not (ids(a) & ids(b))
    # the same structure: what a figure holds is the copy of what the template's holds
    assert a.r_theta["cosserat"] in a.theta.renderers and a.r_theta["cosserat"].data_source is a.src_theta["cosserat"]
    assert a.theta.x_scale is a.dev.y_scale and a.theta.toolbar is not template.theta.toolbar
    a.src_theta["cosserat"].data = {"xs": [np.array([1.0, 2.0])], "ys": [np.array([3.0, 4.0])],
                                    "color": ["red"], "value": [1.0], "label": ["x"]}
    a.src_E.data.update(x=[9.0], y=[8.0])  # the copy's own container, changed in place
    a.theta.title.text = "changed"
    a.theta.renderers.append(a.r_i["coaxial"])
    a.theta_legend.items.append(a.i_legend.items[0])
    for f in (template, b):
        assert f.src_theta["cosserat"].data["xs"] == [] and f.src_E.data["x"] == []
        assert f.theta.title.text == "θ_T against θ_D"
        assert len(f.theta.renderers) == len(template.theta.renderers) == len(a.theta.renderers) - 1
        assert f.theta_legend.items == []
    # a change of a copy's container is seen by its own model, as Bokeh's containers are
    events = []
    a.src_E.on_change("data", lambda attr, old, new: events.append(attr))
    a.src_E.data["y"] = [1.0]
    assert events == ["data"]


def test_a_session_with_the_default_settings_starts_from_figures_showing_them():
    """A session opened with the default settings gets figures copied from a template that
    shows the process's shared solve of them (their sources' arrays, rpam's read-only
    results, shared; nothing writable shared); its first plots() leaves them as they are,
    every later change redraws them; a session opened with other settings draws its own."""
    from rpam_explorer.patches import copies
    from rpam_explorer import explorer
    from rpam_explorer.views.plots import Figures

    Explorer()  # the shared solve exists from here on
    a, b = Explorer(), Explorer()
    assert a.curves._shown is None  # the first solve is over: every later plots() draws
    view = explorer._SHARED["defaults"]
    key = (Figures.__qualname__, id(view), float(a._cursor_time()), a.state.x_axis)
    template = copies.template(key)
    assert template is not None and copies._TEMPLATES[key][1] is view
    ma, mb, mt = _mutables(a.figures), _mutables(b.figures), _mutables(template)
    assert not (set(ma) & set(mt)) and not (set(ma) & set(mb))
    src, tsrc = a.figures.src_theta["double-shearing"], template.src_theta["double-shearing"]
    assert len(src.data["xs"]) == 1 and src.data["xs"][0] is tsrc.data["xs"][0]  # read-only, shared
    assert not src.data["xs"][0].flags.writeable
    before = np.array(src.data["ys"][0], dtype=float)
    a.state.phi = 30.0
    after = np.array(a.figures.src_theta["double-shearing"].data["ys"][0], dtype=float)
    assert not np.allclose(before[-5:], after[-5:], equal_nan=True)
    np.testing.assert_array_equal(np.array(b.figures.src_theta["double-shearing"].data["ys"][0], dtype=float),
                                  before)
    assert np.array_equal(np.array(tsrc.data["ys"][0], dtype=float), before, equal_nan=True)
    c = Explorer({"phi": ["25"]})  # drawn by its own first solve
    assert c.state.phi == 25.0 and c.view is not view
    np.testing.assert_array_equal(np.array(c.figures.src_theta["double-shearing"].data["ys"][0], dtype=float),
                                  drawn(c.view.curves["double-shearing"][0].theta_D,
                                        c.view.curves["double-shearing"][0].theta_T)[1])


def test_figures_copied_or_made_afresh_serialise_the_same_document():
    """A session whose figures are copies (copies.py), already showing the default
    settings' shared solve, has the same document, JSON model for model, as one whose
    figures are made afresh and one whose first solve draws them; and what cannot be copied
    is refused."""
    from bokeh.document import Document
    from bokeh.models import ColumnDataSource, CustomJS, Slider

    from rpam_explorer.patches import copies

    from rpam_explorer import explorer

    _document_json()  # the default settings' solve, shared from here on (explorer._SHARED)
    copied = _document_json()  # figures copied already showing it
    copies.ENABLED = False
    try:
        fresh = _document_json()  # made afresh, then shown it
    finally:
        copies.ENABLED = True
    explorer._SHARED.clear()
    drawn = _document_json()  # the solve made by the session and drawn by its first plots()
    assert copied == fresh == drawn
    s = Slider(start=0, end=1, value=0.5)
    s.on_change("value", lambda attr, old, new: None)
    holder = type("Holder", (), {})()
    holder.model = s
    with pytest.raises(copies.NotCopyable, match="Python callbacks"):
        copies.copy_models(holder)
    holder.model = ColumnDataSource({"x": [1]})
    Document().add_root(holder.model)
    with pytest.raises(copies.NotCopyable, match="belongs to a document"):
        copies.copy_models(holder)
    holder.model = CustomJS(code="")
    holder.callback = print
    with pytest.raises(copies.NotCopyable, match="not a value this module copies"):
        copies.copy_models(holder)
