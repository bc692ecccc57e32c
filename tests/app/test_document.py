"""A session's document: within its model budget, passing Bokeh's integrity checks, the same
when built in steps as at once.
"""

import pytest

pytest.importorskip("panel")
from rpam_explorer import Explorer  # noqa: E402
from ._helpers import _document_json, _opened  # noqa: E402


#: Bokeh models of a freshly opened session's document (the explorer tab; the other tabs
#: are built when first shown). Measured 366 after issue 13's cuts (462 before), 342 with one
#: filter shared by the renderers' views, 355 with the tour button, the chi box, the flow
#: selector and the Data tab, 340 with the message panes made when first needed, 320 with
#: one ticker, formatter, label policy and scale for the six axes, 310 with the material
#: sliders each a box over a slider (controls.BoxSlider) and the preset bar a Row, 300
#: with the lazy tabs' columns empty until built and the two messages above the plots
#: made when first needed (a served session's document has one more, its template's), 283
#: with the preset buttons one group and the duration, integration, family and window
#: boxes built when the sidebar's "more" toggle is first opened, 279 with the status line
#: in the readout's pane and the eps_v row made with its plot, 289 with each legend in a
#: figure of its own (plots.key_figure: two figures, toolbars, columns and a pair of ranges,
#: for a legend drawn only when its items change, not with each slider step): each model costs the
#: server about a millisecond to make and serialise (docs/deployment.md), so a change that
#: adds many should say why and raise this.
MODEL_BUDGET = 290


def test_a_fresh_session_stays_within_its_model_budget():
    ex, doc = _opened()
    n = len(list(doc.models))
    assert 200 < n <= MODEL_BUDGET, f"{n} Bokeh models in a fresh session (budget {MODEL_BUDGET})"


def test_the_sessions_document_passes_bokehs_integrity_checks():
    """The served process skips Bokeh's per-session document validation
    (BOKEH_VALIDATE_DOC=false, serving.py): the checks run here instead, on every tab."""
    from bokeh.core.validation import check_integrity

    ex, doc = _opened()
    for tab in (1, 2, 3):
        ex._tabs.active = tab
    issues = check_integrity(list(doc.models))
    # empty by design (filled when first needed): the tab not shown yet
    placeholders = [ex._lazy_cols["data"]]
    ids = {m.id for p in placeholders for m, _ in p._models.values()}
    empty = [w for w in issues.warning if w.name == "EMPTY_LAYOUT"]
    assert issues.error == [] and len(empty) == 1 and not [w for w in issues.warning if w not in empty]
    assert {w.extra.split("'")[1] for w in empty} == ids


def test_a_session_built_in_steps_is_the_session_built_at_once():
    """serving.session_in_steps (what turns.py runs while a session is created, a part per
    step) puts the same document in place as the served script's one go (an Explorer made
    servable): the same JSON, model for model."""
    from bokeh.document import Document
    from panel.io.state import set_curdoc

    from rpam_explorer import serving

    class Context:  # what session_in_steps reads of a session context
        def __init__(self):
            self._document = Document()

    at_once = Context()
    with set_curdoc(at_once._document):
        serving._session_setup()
        Explorer().__panel__().server_doc(at_once._document, title=serving.TITLE)
    stepped, parts = Context(), 0
    steps = serving.session_in_steps(stepped)
    while True:
        with set_curdoc(stepped._document):
            try:
                next(steps)
            except StopIteration:
                break
        parts += 1
        # nothing is collected into the document before the end (one walk, not one per part)
        assert parts == 1 or len(stepped._document.models) <= 1
    built = serving._BUILT.pop(stepped._document)
    assert isinstance(built, Explorer) and built._tabs is not None
    assert parts >= 15, parts
    assert len(stepped._document.models) == len(at_once._document.models)
    a, b = _document_json(at_once._document), _document_json(stepped._document)
    if a != b:
        k = next(k for k, (x, y) in enumerate(zip(a, b)) if x != y)
        pytest.fail(f"differs at {k}: {a[k - 200:k + 100]!r} / {b[k - 200:k + 100]!r}")
    assert stepped._document.title == serving.TITLE
