"""patches/hoisted.py: the functions with their per-call import made once, compared with the
libraries' own.
"""

import contextlib
import re

import pytest

pytest.importorskip("panel")
from .._helpers import _document_json, _opened  # noqa: E402


def _outcome(fn, *args, **kwargs):
    """What ``fn`` gives: ("value", its repr) or ("error", its type and message)."""
    try:
        return "value", repr(fn(*args, **kwargs))
    except Exception as exc:  # the error is what is compared
        return "error", type(exc).__name__, re.sub(r"id='p\d+'", "id", str(exc))


def test_hoisted_imports_give_what_the_libraries_own_functions_give():
    """hoisted.py: Bokeh's prepare_value made anew with its import hoisted takes, converts
    and refuses values as Bokeh's does (checks on and off); make_id counts on as Bokeh's;
    is_DataModel answers as Bokeh's for every model class; Panel's settings read the same,
    with and without a session, a session's own value included; and a function with
    nothing to hoist, or with a closure, is refused."""
    import panel as pn
    from bokeh.core.has_props import is_DataModel
    from bokeh.core.property.bases import Property
    from bokeh.core.property.singletons import Intrinsic, Undefined
    from bokeh.document import Document
    from bokeh.model import Model
    from bokeh.models import ColumnDataSource, Slider, Title
    from bokeh.plotting import figure
    from bokeh.util import serialization
    from panel.io.state import set_curdoc

    from rpam_explorer.patches import hoisted
    from rpam_explorer.patches.unvalidated import unvalidated

    hoisted.hoist_imports()
    assert hoisted.hoist_imports()  # idempotent
    cases = [(Slider, "value", 0.5), (Slider, "value", "text"), (Slider, "value", Intrinsic),
             (Slider, "value", Undefined), (Slider, "title", None), (Slider, "title", 3),
             (Slider, "bar_color", "#ff0000"), (Slider, "bar_color", "not a colour"),
             (Slider, "margin", (1, 2)), (Slider, "sizing_mode", "fit"), (Slider, "css_classes", ["a"]),
             (ColumnDataSource, "data", {"x": [1, 2]}), (ColumnDataSource, "data", 3)]
    for_models = [(type(figure()), "title", "a title"), (type(figure()), "title", Title(text="t"))]
    try:
        for check in (True, False):
            with contextlib.nullcontext() if check else unvalidated():
                for cls, name, value in cases + for_models:
                    prop = cls.lookup(name).property
                    owners = (cls, cls())
                    got = [_outcome(Property.prepare_value, prop, o, name, value) for o in owners]
                    cur = Property.prepare_value
                    assert getattr(cur, hoisted._MARK, False) or getattr(cur.__wrapped__, hoisted._MARK, False)
                    hoisted.uninstall()
                    want = [_outcome(Property.prepare_value, prop, o, name, value) for o in owners]
                    hoisted.hoist_imports()
                    assert [re.sub(r"p\d+", "p", str(g)) for g in got] == [
                        re.sub(r"p\d+", "p", str(w)) for w in want], (cls.__name__, name, value, check)
        a = serialization.make_id()
        hoisted.uninstall()
        b = serialization.make_id()
        hoisted.hoist_imports()
        c = serialization.make_id()
        assert [int(x[1:]) for x in (a, b, c)] == [int(a[1:]) + k for k in range(3)]
        from bokeh.core import has_props

        classes = list(Model.model_class_reverse_map.values())
        hoisted.uninstall()
        want = [is_DataModel(cls) for cls in classes]
        hoisted.hoist_imports()
        assert has_props.is_DataModel is not is_DataModel
        assert [has_props.is_DataModel(cls) for cls in classes] == want and any(want)
        names = ("sizing_mode", "design", "theme", "css_files", "raw_css", "embed", "nthreads", "notifications")
        doc = Document()
        with set_curdoc(doc):
            pn.config.sizing_mode = "stretch_both"  # this session's own value
        for installed in (True, False):
            (hoisted.hoist_imports if installed else hoisted.uninstall)()
            read = [repr(getattr(pn.config, n)) for n in names]
            with set_curdoc(doc):
                read += [repr(getattr(pn.config, n)) for n in names]
            if installed:
                ours_read = read
        assert ours_read == read and "'stretch_both'" in read[len(names):]
    finally:
        hoisted.hoist_imports()
    with pytest.raises(ValueError, match="no import to hoist"):
        hoisted.hoisted(_outcome)
    x = 1
    with pytest.raises(ValueError, match="closure"):
        hoisted.hoisted(lambda: x)


def test_a_session_built_with_the_imports_hoisted_is_the_same_document():
    """A session's document, JSON model for model, is the same with hoisted.py's functions
    as with the libraries' own."""
    from rpam_explorer.patches import hoisted

    hoisted.hoist_imports()
    ours = _document_json()
    hoisted.uninstall()
    try:
        theirs = _document_json()
    finally:
        hoisted.hoist_imports()
    assert ours == theirs
