"""patches/hoisted.py: the functions with their per-call import answered once, compared with
the libraries' own."""

import pytest

pytest.importorskip("panel")
from .._helpers import _document_json, _opened  # noqa: E402


def test_hoisted_imports_give_what_the_libraries_own_functions_give():
    """hoisted.py: is_DataModel answers as Bokeh's for every model class, in each module that
    holds Bokeh's; Panel's settings read the same, with and without a session, a session's own
    value included; and no library source is compiled (no function of Bokeh's replaced by one
    made from its text)."""
    import importlib

    import panel as pn
    from bokeh.core.has_props import is_DataModel
    from bokeh.core.property.bases import Property
    from bokeh.document import Document
    from bokeh.model import Model
    from bokeh.util import serialization
    from panel.io.state import set_curdoc

    from rpam_explorer.patches import hoisted

    prepare_value, make_id = Property.prepare_value, serialization.make_id
    hoisted.hoist_imports()
    assert hoisted.hoist_imports()  # idempotent
    try:
        assert Property.prepare_value is prepare_value and serialization.make_id is make_id
        classes = list(Model.model_class_reverse_map.values())
        hoisted.uninstall()
        want = [is_DataModel(cls) for cls in classes]
        hoisted.hoist_imports()
        for name in hoisted.DATA_MODEL_HOLDERS:
            mod = importlib.import_module(name)
            assert mod.is_DataModel is not is_DataModel and mod.is_DataModel.__wrapped__ is is_DataModel
            assert [mod.is_DataModel(cls) for cls in classes] == want and any(want)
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
