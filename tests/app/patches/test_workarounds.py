"""patches/workarounds.py: the per-session workarounds of Panel's widgets (no debounce nor busy
counter, a slider's value put on its step, a change's messages held until the websocket is free).
"""

import pytest

pytest.importorskip("panel")
from rpam_explorer import query  # noqa: E402


def test_slider_changes_skip_panels_busy_counter(ex):
    """Panel counts every browser change in the process-wide pn.state.busy (for busy
    indicators, which this app has none of); the model sliders' values are not counted."""
    import panel as pn

    flips = []
    pn.state.param.watch(lambda e: flips.append(e.new), "busy")
    try:
        for name in ("phi", "h", "theta0"):
            ex.controls.widgets[name].slider._process_events({"value": 31.0 if name == "phi" else 1.5})
        assert ex.state.phi == 31.0 and ex.state.h == 1.5 and ex.state.theta0 == 1.5
        assert flips == []
        ex.controls.open_more()
        ex.controls.widgets["family"]._process_events({"value": "phi"})  # any other widget is counted as before
        assert flips == [True, False]
    finally:
        pn.state.param.unwatch(pn.state.param.watchers["busy"]["value"][-1])


def test_a_slider_value_off_its_step_by_round_off_is_put_on_it(ex):
    """workarounds.slider_on_step: the values the page's slider sent after one keyboard step
    (measured in Chromium: φ 35 -> 34.49999999999999, θ_T⁰ 45 -> 44.49999999999997) reach the
    state, the solve, the text box and the link as 34.5 and 44.5; a value off the grid by
    more than round-off, and any value typed in the box, is kept as it is."""
    from rpam_explorer.patches.workarounds import decimals, on_step

    assert [decimals(x) for x in (0.05, 0.5, 90.0, 1e-05, -90.0, 2.5e-3)] == [2, 1, 0, 5, 0, 4]
    assert on_step(34.49999999999999, 0.5, 0.5) == 34.5
    assert on_step(44.49999999999997, -90.0, 0.5) == 44.5
    assert on_step(1.9500000000000002, 0.0, 0.05) == 1.95
    assert on_step(34.3, 0.5, 0.5) == 34.3 and on_step(7.0, 0.5, 0.5) == 7.0
    assert on_step(None, 0.5, 0.5) is None and on_step(3.25, 0.0, 0) == 3.25
    sent = {"phi": (34.49999999999999, 34.5), "theta0": (44.49999999999997, 44.5),
            "h": (1.9500000000000002, 1.95)}
    for name, (raw, shown) in sent.items():
        ex.controls.widgets[name].slider._process_events({"value": raw})
        assert getattr(ex.state, name) == shown, name
        assert ex.controls.widgets[name].box.value == shown, name
    assert ex.view.params["phi"] == 34.5 and ex.view.params["theta0"] == 44.5
    assert "&phi=34.5&" in query.write(ex.settings()) and "&theta0=44.5&" in query.write(ex.settings())
    assert "34.5" in ex.csv_text() and "34.49999" not in ex.csv_text()
    ex.controls.widgets["phi"].box._process_events({"value": 34.49999999999999})
    assert ex.state.phi == 34.49999999999999  # typed: the user's value


def test_every_control_handles_its_browser_changes_and_clicks_held_when_free(ex):
    """Each control's browser changes (and each button's clicks) run through
    workarounds.one_message: under one hold, once the websocket is free. The slider's own
    effect is checked over the Bokeh protocol in tests/app/test_serve.py."""
    from rpam_explorer.patches.workarounds import parts as _parts

    cal = ex.build("calibration")
    ex.controls.open_more()
    controls = [*ex.controls.widgets.values(), ex.controls.more, ex.curves.presets, *cal.widgets.values(),
                cal.button, cal.use_h]
    assert {"t_end", "family", "window_hi"} <= set(ex.controls.widgets)
    for w in controls:
        for part in _parts(w):
            for name in ("_change_event", "_process_bokeh_event"):
                assert getattr(part, name).__qualname__ == "held_when_free.<locals>.held", (part, name)
    assert len(_parts(ex.controls.widgets["phi"])) == 3
