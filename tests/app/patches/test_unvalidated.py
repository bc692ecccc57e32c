"""patches/unvalidated.py: Bokeh's property checks off while a session is built in steps."""

import contextlib

import pytest

pytest.importorskip("panel")
from rpam_explorer import Explorer  # noqa: E402
from .._helpers import _document_json, _opened  # noqa: E402


def test_a_session_built_without_bokehs_validation_is_the_same_document():
    """unvalidated.py: a session built with Bokeh's property checks off (as each step of a
    served build is) is the same JSON, model for model, as one built with them on, for the
    default settings and for a link's (dilatancy, a family, another flow, the presentation
    layout); a property Bokeh converts (a figure's title given as text) is still converted;
    the checks are back on after each step, a failing one included."""
    from bokeh.core.property.bases import Property
    from bokeh.document import Document
    from bokeh.models import Slider
    from bokeh.plotting import figure

    from rpam_explorer.patches.unvalidated import steps_unvalidated, unvalidated

    def built(args, check):
        doc = Document()
        with contextlib.nullcontext() if check else unvalidated():
            ex = Explorer(args)
            doc.add_root(ex.__panel__().get_root(doc))
        assert Property._should_validate
        if args:  # the link's settings taken
            assert (ex.state.chi, ex.state.family, ex.state.flow, ex.state.layout) == (
                5.0, "phi", "simple-shear", "presentation")
        return _document_json(doc)

    link = {"chi": ["5"], "family": ["phi"], "flow": ["simple-shear"], "layout": ["presentation"]}
    for args in ({}, link):
        a, b = built(args, True), built(args, False)
        if a != b:
            k = next(k for k, (x, y) in enumerate(zip(a, b)) if x != y)
            pytest.fail(f"{args}: differs at {k}: {a[k - 200:k + 100]!r} / {b[k - 200:k + 100]!r}")
    with unvalidated():
        assert not Property._should_validate
        Slider(start=0, end=1, value=0.5, step="not checked")  # taken as given
        assert figure(title="as text").title.text == "as text"  # converted to a Title
    with pytest.raises(ValueError, match="step"):
        Slider(start=0, end=1, value=0.5, step="checked")
    seen = []

    def parts():
        seen.append(Property._should_validate)
        yield
        seen.append(Property._should_validate)
        raise RuntimeError("a failing part")

    steps = steps_unvalidated(parts())
    next(steps)
    assert seen == [False] and Property._should_validate
    with pytest.raises(RuntimeError):
        next(steps)
    assert seen == [False, False] and Property._should_validate
