"""The explorer's logic without a server: state in, the data the plots read out.

The Explorer is built directly (as a served session builds it); the Bokeh sources it
fills are what the browser draws, so checking them checks the plots.
"""

import contextlib
import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest

import rpam

APP = Path(__file__).resolve().parents[1] / "app"
sys.path.insert(0, str(APP))

pytest.importorskip("panel")
from rpam_explorer import Explorer, query  # noqa: E402
from rpam_explorer.curves import PRESET_NAMES  # noqa: E402
from rpam_explorer.plots import MODEL_ORDER  # noqa: E402


@pytest.fixture
def ex():
    return Explorer()


def ys(ex, model, k=0, plot="theta"):
    src = (ex.figures.src_theta if plot == "theta" else ex.figures.src_i)[model]
    return np.asarray(src.data["ys"][k], dtype=float)


def test_defaults_are_the_papers_section_4(ex):
    assert ex.state.phi == 35.0 and ex.state.h == 2.0 and ex.state.theta0 == 45.0 and ex.state.t_end == 20.0
    assert ex.state.A == pytest.approx(0.04 * math.pi) and ex.state.omega == pytest.approx(0.1 * math.pi)
    assert set(ex.view.curves) == set(MODEL_ORDER)


def _arrays_of(view):
    """Every array of an rpam.Exploration (its curves, flow and bounds)."""
    import dataclasses

    results = [view.flow, *(r for batch in view.curves.values() for r in batch)]
    results += list(view.bounds) if view.bounds else []
    for r in results:
        for f in dataclasses.fields(r):
            a = getattr(r, f.name)
            if isinstance(a, np.ndarray):
                yield a


def test_sessions_opened_with_the_defaults_share_one_read_only_solve():
    """The Exploration of the default settings is solved once per process and handed to
    every session that opens with them; it cannot be changed (frozen, read-only mappings and
    arrays, the masks too), and other settings are solved per session."""
    import dataclasses

    a, b = Explorer(), Explorer()
    assert a.view is b.view and a.view.params["phi"] == 35.0
    arrays = list(_arrays_of(a.view))
    assert len(arrays) > 40 and not any(x.flags.writeable for x in arrays)
    assert not any(np.ma.getmaskarray(x).flags.writeable for x in arrays if np.ma.isMaskedArray(x))
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.view.notes = ("x",)
    with pytest.raises(TypeError):
        a.view.curves["double-shearing"] = None
    with pytest.raises(ValueError):
        a.view.curves["double-shearing"][0].theta_T[0] = 1.0
    shared = a.view
    a.state.phi = 30.0  # a session's own solve; the other keeps the shared one
    assert a.view is not shared and a.view.params["phi"] == 30.0 and b.view is shared
    a.state.phi = 35.0  # back to the defaults: the shared one again
    assert a.view is shared
    c = Explorer(session_args={"phi": [b"30"]})
    assert c.view is not shared and c.view.params["phi"] == 30.0


def test_plots_read_the_solvers_arrays(ex):
    ds = rpam.solve("double-shearing", phi=35.0)
    assert np.array_equal(ys(ex, "double-shearing"), ds.theta_T.filled(np.nan))
    assert np.array_equal(ex.figures.src_theta["double-shearing"].data["xs"][0], ds.theta_D)
    assert np.array_equal(ys(ex, "double-shearing", plot="i"), ds.i.filled(np.nan))
    assert np.array_equal(ex.figures.src_E.data["x"], ds.E_alpha)
    assert np.array_equal(ex.figures.src_D.data["y"], ds.D_beta)
    # Cosserat at phi = 35: gaps (NaN) where there is no real solution, and a note on the plot
    cs = rpam.solve("cosserat", phi=35.0)
    y = ys(ex, "cosserat")
    assert np.array_equal(np.isnan(y), ~cs.valid)
    assert "no real solution" in ex.figures.note_theta.text
    assert "no real solution" in ex.figures.note_i.text
    # the band and its +/- phi/2 bounds
    fr = rpam.solve("free-rotating", phi=35.0)
    assert np.allclose(np.max(ys(ex, "free-rotating", plot="i")), 17.5)
    assert np.array_equal(ys(ex, "free-rotating")[: fr.t.size], fr.theta_T_upper)


def test_a_change_is_one_solve_updating_every_plot_in_place(ex, monkeypatch):
    sources = ex.figures.sources()
    figs = (ex.figures.strain, ex.figures.theta, ex.figures.dev)
    before = ys(ex, "revised-double-shearing").copy()
    calls = []
    real = rpam.explore
    monkeypatch.setattr(rpam, "explore", lambda *a, **k: calls.append(1) or real(*a, **k))
    ex.state.phi = 30.0
    assert len(calls) == 1
    assert ex.figures.sources() == sources  # same objects, new data
    assert (ex.figures.strain, ex.figures.theta, ex.figures.dev) == figs
    after = ys(ex, "revised-double-shearing")
    assert not np.array_equal(before, after)
    assert np.array_equal(after, rpam.solve("revised-double-shearing", phi=30.0, h=2.0).theta_T)


def test_invalid_entry_shows_the_solvers_message_and_keeps_the_plot(ex):
    before = ys(ex, "double-shearing").copy()
    ex.state.phi = 95.0
    with pytest.raises(rpam.ParameterError) as e:
        rpam.solve("double-shearing", phi=95.0)
    assert ex.controls.messages["phi"].visible and ex.controls.messages["phi"].object == str(e.value)
    assert np.array_equal(ys(ex, "double-shearing"), before)
    ex.state.phi = 30.0
    assert not ex.controls.messages["phi"].visible
    ex.state.h = -3.0
    assert ex.controls.messages["h"].visible and "h = -3.0" in ex.controls.messages["h"].object
    ex.state.h = 2.0
    ex.state.family = "theta0"
    ex.state.family_values = "0, banana"
    assert ex.controls.messages["values"].visible and "banana" in ex.controls.messages["values"].object
    ex.state.family_values = "0, 4000"
    assert "theta0" in ex.controls.messages["values"].object


def test_csv_is_the_solvers_text(ex):
    ex.state.param.update(phi=28.0, theta0=10.0)
    assert ex.csv_text("double-shearing") == rpam.solve("double-shearing", phi=28.0, theta0=10.0).to_csv()
    assert ex.csv_text("revised-double-shearing") == rpam.solve(
        "revised-double-shearing", phi=28.0, h=2.0, theta0=10.0).to_csv()
    ex.state.family = "theta0"
    ex.state.family_values = "0, 45, 90"
    text = ex.csv_text("double-shearing")
    assert text == rpam.solve_batch("double-shearing", phi=28.0, theta0=[0.0, 45.0, 90.0]).to_csv(vary="theta0")
    meta, cols = rpam.read_csv(text)
    assert sorted(set(cols["theta0_deg"])) == [0.0, 45.0, 90.0]
    assert len(meta["commands"]) == 3
    assert ex._csv_filename() == "rpam-double-shearing-theta0-family.csv"


def test_euler_and_rotation_duration(ex):
    ex.state.param.update(method="euler", dt=2e-4)
    r = ex.view.result("double-shearing")
    assert r.method == "euler" and r.stats.dt == 2e-4
    assert ex.csv_text("double-shearing") == rpam.solve(
        "double-shearing", phi=35.0, method="euler", dt=2e-4).to_csv()
    ex.state.param.update(method="adaptive", duration="rotation", rotation=720.0)
    assert ex.view.params["t_end"] == rpam.t_end_for_rotation(720.0, ex.state.omega)
    assert float(rpam.rotation_of(ex.view.flow)[-1]) == pytest.approx(720.0)


@pytest.mark.parametrize("name", PRESET_NAMES)
def test_presets_set_what_they_claim(ex, name):
    p = rpam.get_preset(name)
    assert ex.apply_preset(name)
    assert set(ex.state.models) == set(p["models"])
    for key in ("phi", "h", "theta0", "A", "omega", "t_end"):
        if key in p:
            assert getattr(ex.state, key) == pytest.approx(p[key]), key
    if "family" in p:
        assert ex.state.family == p["family"]
        assert list(ex.view.values) == list(p["values"])
        for m in p["models"]:
            if rpam.depends_on(m, p["family"]):
                assert [r.params[p["family"]] for r in ex.view.curves[m]] == list(p["values"])
    else:
        assert ex.state.family == "none"
    caption = "".join(_text_of(ex.curves.caption.object))
    assert p["caption"] in caption and caption.startswith(p["title"] + " — ")
    assert f"see REPRODUCTION.md §{p['section']}" in caption


def test_a_preset_is_one_button_of_a_group_pressed_while_its_settings_hold(ex):
    """The presets are one group of buttons: a click (the browser's ``active``) applies its
    preset and leaves its button pressed; a setting changed afterwards, or a tour step,
    releases it, without applying anything; pressing it again applies it again."""
    group = ex.curves.presets
    assert group.value is None and list(group.options.values()) == list(PRESET_NAMES)
    group._process_events({"active": PRESET_NAMES.index("fig4b")})
    p = rpam.get_preset("fig4b")
    assert group.value == "fig4b" and ex.state.family == "h"
    assert [r.params["h"] for r in ex.view.curves["revised-double-shearing"]] == list(p["values"])
    assert p["caption"] in "".join(_text_of(ex.curves.caption.object))
    ex.state.phi = 30.0  # a setting of the user's: no longer the preset's
    assert group.value is None and ex.view.params["phi"] == 30.0 and ex.state.family == "h"
    group._process_events({"active": PRESET_NAMES.index("fig4b")})
    assert group.value == "fig4b" and ex.view.params["phi"] == p["phi"]
    ex.state.x_axis = "theta_D"  # a view setting: still the preset's
    assert group.value == "fig4b"
    ex.apply_settings({"phi": 25.0})  # a tour step
    assert group.value is None and ex.view.params["phi"] == 25.0
    ex.apply_preset("fig1")  # from Python (a test, a notebook): pressed as well
    assert group.value == "fig1"


def test_the_more_settings_are_built_when_first_opened_or_needed():
    """Duration, integration, curve family and readout window: not built when a session
    opens (their settings are the state's all the same), built under the toggle when it is
    first opened, hidden and shown again by it; a message for one of them (a link's bad
    value) builds and opens them, the message beside its control."""
    from rpam_explorer.controls import MORE_WIDGETS

    ex = Explorer({"t_end": ["30"], "family": ["phi"], "values": ["30, 40"]})
    sidebar = ex.__panel__()[0][0]
    assert not set(MORE_WIDGETS) & set(ex.controls.widgets) and ex.controls.more_area is None
    assert ex.view.params["t_end"] == 30.0 and list(ex.view.values) == [30.0, 40.0]
    assert sidebar.objects.index(ex.controls.more) + 1 < len(sidebar.objects)
    ex.controls.more.value = True
    area = ex.controls.more_area
    assert area.visible and sidebar.objects[sidebar.objects.index(ex.controls.more) + 1] is area
    w = ex.controls.widgets
    assert w["t_end"].value == 30.0 and w["family"].value == "phi" and w["values"].value == "30, 40"
    w["t_end"].value = 25.0
    assert ex.view.params["t_end"] == 25.0
    ex.controls.more.value = False
    assert not area.visible and ex.controls.more_area is area
    ex.controls.more.value = True
    assert area.visible and ex.controls.more_area is area and w["t_end"] is ex.controls.widgets["t_end"]
    bad = Explorer({"t_end": ["-5"], "method": ["euler"], "dt": ["0"]})
    sidebar = bad.__panel__()[0][0]
    area = bad.controls.more_area
    assert area is not None and area.visible and bad.controls.more.value
    for c, anchor in (("t_end", "t_end"), ("dt", "dt")):
        msg = bad.controls.messages[c]
        assert msg.visible and "From the link" in msg.object, c
        assert area.objects[area.objects.index(bad.controls.widgets[anchor]) + 1] is msg, c
    assert bad.view.params["t_end"] == 20.0
    bad.controls.more.value = False  # closed by the user, then a message for one of its boxes
    bad.state.t_end = -1.0
    assert area.visible and bad.controls.more.value and bad.controls.messages["t_end"].visible


def test_readout_is_window_mean_i(ex):
    ex.state.param.update(window_lo=120.0, window_hi=300.0)
    r = rpam.solve("revised-double-shearing", phi=35.0, h=2.0)
    mean = rpam.window_mean_i(r, (120.0, 300.0))
    assert f"{mean:.4f}°" in ex.curves.readout.object


def _text_of(html_text):
    """The text of an HTML fragment, one entry per paragraph or list item."""
    from html.parser import HTMLParser

    out = []

    class P(HTMLParser):
        def handle_starttag(self, tag, attrs):
            if tag in ("p", "li"):
                out.append("")

        def handle_data(self, data):
            out[-1] += data

    P().feed(html_text)
    return out


def test_readout_lists_every_average_as_escaped_html(ex):
    """The readout is HTML written by the app (not Markdown rendered on the server): one
    item per curve; text with < > & in it arrives as text."""
    ex.state.param.update(phi=40.0, window_lo=120.0, window_hi=300.0)
    lines = _text_of(ex.curves.readout.object)
    assert lines[0] == "Averaged i over 120°–300° of rotation (rpam.window_mean_i)"
    for m, rows in ex.view.mean_i.items():
        for _, mean, msg in rows:
            title = rpam.MODELS[m].title
            if mean is not None:
                assert f"{title}: ⟨i⟩ = {mean:.4f}°" in lines
            elif m != "free-rotating":
                assert f"{title}: no average — {msg}" in lines
    from rpam_explorer.curves import paragraph as _paragraph

    assert _text_of(_paragraph("|2 sin φ cos 2ωt| > 1 & <b>")) == ["|2 sin φ cos 2ωt| > 1 & <b>"]
    assert lines[-1] == f"Solved: t_end = 20 s, {len(MODEL_ORDER)} curve(s), total rotation of θ_D 360°."
    assert _text_of(ex.curves.cursor_readout.object)[0].startswith("t = 0 s, θ_D = 45°")


def test_a_change_sets_no_message_pane_that_stays_the_same(ex):
    """Each change used to set all 15 message panes; now only those whose text changes. A
    pane is made the first time its control has a message (a session opens with none)."""
    assert sorted(ex.controls.messages) == []
    sets = []
    for pane in [ex.controls.messages[c] for c in ("phi", "A", "url", "other")]:
        pane.param.watch(lambda *es: sets.extend(e.name for e in es), ["object", "visible"],
                         onlychanged=False)
    for phi in (20.0, 25.5, 31.0):
        ex.state.phi = phi
    assert sets == []
    ex.state.A = 0.0  # out of range: its message appears, and goes when the value is good again
    assert ex.controls.messages["A"].visible and "A" in ex.controls.messages["A"].object
    ex.state.A = 0.1
    assert not ex.controls.messages["A"].visible and ex.controls.messages["A"].object == ""
    assert sorted(sets) == ["object", "object", "visible", "visible"]


def test_the_messages_above_the_plots_are_made_in_their_place_when_first_needed():
    """The "url" and "other" panes are made when first needed, after the preset bar in the
    main column, "url" before "other" whichever came first; one made before the layout is
    laid out in that place too."""
    ex = Explorer()
    main = ex.__panel__()[0][1]
    presets = ex.curves._presets
    assert not any(c in ex.controls.messages for c in ("url", "other"))
    other = ex.controls.messages["other"]
    url = ex.controls.messages["url"]
    at = main.objects.index(presets)
    assert main.objects[at + 1:at + 3] == [url, other]
    ex.controls.show({"other": "a message"})
    assert other.visible and other.object == "a message" and not url.visible
    early = Explorer({"phi": ["35"], "nonsense": ["1"]})  # an unknown parameter: a "url" message
    assert "nonsense" in early.controls.messages["url"].object
    main = early.__panel__()[0][1]
    at = main.objects.index(early.curves._presets)
    assert main.objects[at + 1] is early.controls.messages["url"] and "other" not in early.controls.messages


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
    from rpam_explorer.workarounds import decimals, on_step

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


def test_time_cursor_moves_the_markers(ex):
    ex.state.cursor = 50
    t = ex.view.params["t_end"] * 50 / 200
    r = rpam.solve("double-shearing", phi=35.0)
    s = rpam.state_at(r, t)
    assert s["theta_T"] in ex.figures.src_theta_now.data["y"]
    assert ex.figures.src_strain_now.data["x"][0] == s["E_alpha"]
    assert ex.figures.span_i.location == s["t"]


def test_url_round_trip_restores_every_setting():
    a = Explorer()
    a.state.param.update(phi=27.5, h=3.25, theta0=10.0, family="theta0", family_values="0, 30",
                   models=["double-shearing", "coaxial"], x_axis="theta_D", cursor=40)
    search = query.write(a.settings())
    from urllib.parse import parse_qs
    args = {k: [v.encode() for v in vs] for k, vs in parse_qs(search[1:]).items()}
    assert set(args) == set(query.KEYS)
    b = Explorer(session_args=args)
    assert b.settings() == a.settings()
    assert not any(m.visible for m in b.controls.messages.values())


@pytest.mark.parametrize("key,raw", [
    ("phi", "nan"), ("phi", "abc"), ("phi", "1e999"), ("phi", "1e308"), ("phi", "-4"),
    ("theta0", "1e300"), ("h", "-7"), ("A", "0"), ("t_end", "-1"), ("dt", "0"), ("models", "xx"),
    ("family", "zeta"), ("values", "1,,x"), ("window_lo", "900"), ("zzz", "1"), ("phi", "9" * 600),
    ("cursor", "9999"), ("cursor", "1.5"), ("x_axis", "sideways"),
])
def test_hostile_link_values_give_a_message_and_safe_values(key, raw):
    args = {key: [raw.encode()]}
    if key == "dt":
        args["method"] = [b"euler"]
    b = Explorer(session_args=args)
    assert b.view is not None  # a view was solved
    shown = [m.object for m in b.controls.messages.values() if m.visible]
    if key == "window_lo":
        assert "window" in b.curves.readout.object
    else:
        assert shown, f"no message for {key}={raw}"
    for name in ("phi", "h", "theta0", "A", "omega", "t_end", "dt"):
        assert math.isfinite(getattr(b.state, name))
    assert b.state.phi == 35.0 or key != "phi"


def test_sessions_do_not_share_state():
    a, b = Explorer(), Explorer()
    a.state.phi = 20.0
    assert b.state.phi == 35.0
    assert a.figures.src_theta["double-shearing"] is not b.figures.src_theta["double-shearing"]
    assert not np.array_equal(ys(a, "double-shearing"), ys(b, "double-shearing"))
    a._release()
    assert a.view is None and all(len(v) == 0 for v in a.figures.src_E.data.values())
    assert b.view is not None


def test_no_real_solution_is_shaded_where_the_solver_masks(ex):
    cs = rpam.solve("cosserat", phi=35.0)
    strips = ex.figures.src_none_i.data
    assert len(strips["x0"]) >= 1
    bad = ~cs.valid
    for x0, x1 in zip(strips["x0"], strips["x1"]):
        inside = (cs.t >= x0) & (cs.t <= x1)
        assert bad[inside].all()
    covered = np.zeros_like(bad)
    for x0, x1 in zip(strips["x0"], strips["x1"]):
        covered |= (cs.t >= x0) & (cs.t <= x1)
    assert np.array_equal(covered, bad)
    ex.state.phi = 25.0
    assert ex.figures.src_none_i.data["x0"] == []


def test_calibrate_h_view_is_rpam_calibrate_h(ex):
    c = ex.calibrate()
    expect = rpam.calibrate_h(35.0, -25.0, 1.0, theta0=45.0, A=ex.state.A, omega=ex.state.omega)
    assert c.h == expect.h
    assert f"{expect.h:.5g}" in ex.calibration.result.object
    ex.calibration.apply()
    assert ex.state.h == expect.h and "revised-double-shearing" in ex.state.models
    assert ex.view.params["t_end"] == rpam.t_end_for_rotation(720.0, ex.state.omega)
    mean = rpam.window_mean_i(ex.view.result("revised-double-shearing"), (120.0, 720.0))
    assert abs(mean - -25.0) <= 1.0
    ex.state.i_target = 5.0
    assert ex.calibrate() is None
    assert ex.calibration.message.visible and "i_target" in ex.calibration.message.object


def test_lock_map_view_places_the_models_with_rpam_where(ex):
    ex.build("lockmap")
    data = ex.lockmap.figure.src_points.data
    p = rpam.where("revised-double-shearing", phi=35.0, h=2.0, A=ex.state.A, omega=ex.state.omega)
    assert p.a in data["a"] and p.b in data["b"]
    ex.state.h = 1.0
    p1 = rpam.where("revised-double-shearing", phi=35.0, h=1.0, A=ex.state.A, omega=ex.state.omega)
    assert p1.a in ex.lockmap.figure.src_points.data["a"]
    assert p1.state in ex.lockmap.text.object


def _plotted_sources(fig):
    return {id(s) for s in [fig.src_E, fig.src_D, fig.src_bounds, fig.src_none_theta, fig.src_none_i,
                            *fig.src_theta.values(), *fig.src_i.values()]}


def test_legends_do_not_reach_the_plotted_data(ex):
    # Bokeh rebuilds a legend whenever a model its items reach changes: the items hold
    # stand-in renderers over constant sources, never a source that an update replaces
    from bokeh.models import ColumnDataSource

    f = ex.figures
    plotted = _plotted_sources(f)
    for legend in (f.theta_legend, f.i_legend):
        reached = {id(m) for item in legend.items for m in item.references()
                   if isinstance(m, ColumnDataSource)}
        assert reached and not reached & plotted
    before = {id(item): [dict(r.data_source.data) for r in item.renderers]
              for legend in (f.theta_legend, f.i_legend) for item in legend.items}
    for phi in (34, 20, 33.5):  # new curves, strips coming and going
        ex.state.phi = phi
        after = {id(item): [dict(r.data_source.data) for r in item.renderers]
                 for legend in (f.theta_legend, f.i_legend) for item in legend.items}
        assert after == before
    # every stand-in's click toggles the real renderer: each plotted renderer is paired once
    for legend, reals in ((f.theta_legend, [*f.r_theta.values(), f.r_none_theta]),
                          (f.i_legend, [*f.r_i.values(), f.r_none_i, f._rb])):
        (cb,) = legend.js_event_callbacks["legend_item_click"]
        assert [id(r) for r in cb.args["reals"]] == [id(r) for r in reals]
        pairs = dict(zip(map(id, cb.args["stand_ins"]), cb.args["reals"]))
        for item in legend.items:
            real = pairs[id(item.renderers[0])]
            assert type(real.glyph) is type(item.renderers[0].glyph)
            for prop in ("line_dash", "line_width", "fill_alpha"):  # same look (the colour: below)
                if prop in real.glyph.properties():
                    mine, theirs = getattr(item.renderers[0].glyph, prop), getattr(real.glyph, prop)
                    plain = lambda v: getattr(v, "value", getattr(v, "field", v))  # noqa: E731
                    assert plain(mine) == plain(theirs)


def test_the_layout_keeps_its_size_as_phi_crosses_30_degrees(ex):
    # the note line and the "no real solution" key stay while the Cosserat-type model is
    # shown, so a note coming or going does not re-lay out the page (only their text changes)
    f = ex.figures
    labels = lambda legend: [item.label["value"] for item in legend.items]  # noqa: E731
    ex.state.phi = 35
    assert "no real solution" in f.note_theta.text and f.src_none_theta.data["x0"]
    at35 = labels(f.theta_legend), labels(f.i_legend)
    ex.state.phi = 25
    assert f.note_theta.text == f.note_i.text == "\u00a0" and not f.src_none_theta.data["x0"]
    assert (labels(f.theta_legend), labels(f.i_legend)) == at35
    assert "no real solution (shaded)" in at35[0] and "no real solution (shaded)" in at35[1]
    ex.state.models = ["double-shearing", "coaxial"]  # no model that can lack a solution: no key
    assert not any("no real solution" in x for x in labels(f.theta_legend) + labels(f.i_legend))


def test_ranges_stay_in_the_browser(ex):
    # auto-ranged in the browser and not sent back: no message per repaint, zoom kept there
    for fig in (ex.figures.strain, ex.figures.theta, ex.figures.dev):
        assert not fig.x_range.syncable and not fig.y_range.syncable


def test_legend_icons_show_each_models_first_curve_colour(ex):
    f = ex.figures
    for family in ("none", "phi"):  # one base colour; then a family's darkest shade
        ex.state.family = family
        for m in ex.view.curves:
            first = f.src_theta[m].data["color"][0]
            for stand_in in (f.legend_theta[m], f.legend_i[m]):
                assert stand_in.glyph.line_color == first
                if m == "free-rotating":
                    assert stand_in.glyph.fill_color == first


def test_legend_stand_ins_share_one_source_and_view_per_figure(ex):
    """One constant source serves every stand-in of a figure (each its own view: a shared
    one made the legends rebuild), and the plotted renderers carry no nonselection glyph
    of their own."""
    f = ex.figures
    for fig, stand_ins in ((f.theta, [*f.legend_theta.values(), f.legend_none_theta]),
                           (f.dev, [*f.legend_i.values(), f.legend_none_i, f.legend_bounds])):
        assert len({id(r.data_source) for r in stand_ins}) == 1
        assert len({id(r.view) for r in stand_ins}) == len(stand_ins)
        assert stand_ins[0].data_source.data["x0"][0] != stand_ins[0].data_source.data["x0"][0]  # NaN
    for r in [*f.r_theta.values(), *f.r_i.values()]:
        assert r.nonselection_glyph == "auto"


def test_every_control_handles_its_browser_changes_and_clicks_held_when_free(ex):
    """Each control's browser changes (and each button's clicks) run through
    workarounds.one_message: under one hold, once the websocket is free. The slider's own
    effect is checked over the Bokeh protocol in test_app_serve.py."""
    from rpam_explorer.workarounds import parts as _parts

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
#: in the readout's pane and the eps_v row made with its plot: each model costs the
#: server about a millisecond to make and serialise (docs/deployment.md), so a change that
#: adds many should say why and raise this.
MODEL_BUDGET = 284


def _opened():
    from bokeh.document import Document

    ex = Explorer()
    doc = Document()
    doc.add_root(ex.__panel__().get_root(doc))
    return ex, doc


def test_a_fresh_session_stays_within_its_model_budget():
    ex, doc = _opened()
    n = len(list(doc.models))
    assert 200 < n <= MODEL_BUDGET, f"{n} Bokeh models in a fresh session (budget {MODEL_BUDGET})"


def test_the_six_axes_share_their_stateless_models_and_keep_their_labels():
    """plots.Figures._axes: each figure has one linear x axis below and one y axis left,
    labelled with units, each with its grid line, as figure() makes them; the six axes share
    one ticker, formatter and label policy, the figures one scale (none holds state)."""
    from bokeh.models import Grid, LinearAxis

    ex, doc = _opened()
    f = ex.figures
    axes = []
    for fig, x, y in ((f.strain, "E_α [-],  D_α [1/s]", "E_β [-],  D_β [1/s]"),
                      (f.theta, "θ_D [°]", "θ_T [°]"), (f.dev, "t [s]", "i [°]")):
        assert [type(a) for a in fig.below if isinstance(a, LinearAxis)] == [LinearAxis]
        assert [type(a) for a in fig.left] == [LinearAxis]
        assert (fig.xaxis[0].axis_label, fig.yaxis[0].axis_label) == (x, y)
        grids = [g for g in fig.center if isinstance(g, Grid)]
        assert [(g.dimension, g.axis) for g in grids] == [(0, fig.xaxis[0]), (1, fig.yaxis[0])]
        assert fig.x_scale is fig.y_scale is f.strain.x_scale
        axes += [fig.xaxis[0], fig.yaxis[0]]
    for prop in ("ticker", "formatter", "major_label_policy"):
        assert len({id(getattr(a, prop)) for a in axes}) == 1, prop
    assert {type(m).__name__ for m in doc.models}.isdisjoint({"LogAxis", "DatetimeAxis"})


def test_hidden_tabs_are_built_when_first_shown():
    ex, doc = _opened()
    names = lambda: {m.name for m in doc.models}  # noqa: E731
    labels = lambda: [getattr(m, "label", None) for m in doc.models]  # noqa: E731
    assert ex.lockmap is None and ex.calibration is None and ex.element is None
    assert "fig-lockmap" not in names() and "Calibrate h (rpam.calibrate_h)" not in labels()
    assert "fig-element" not in names() and "element-frames" not in names()
    cols = ex._lazy_cols  # until built: empty, with Panel's loading spinner
    assert all(c.loading and c.objects == [] for c in cols.values())
    ex._tabs.active = 3  # Calibrate h
    assert ex.calibration is not None and ex.lockmap is None
    assert not cols["calibration"].loading and len(cols["calibration"].objects) == 1
    assert cols["lockmap"].loading and cols["lockmap"].objects == []
    assert "Calibrate h (rpam.calibrate_h)" in labels()  # now in the document
    ex._tabs.active = 2  # Lock map
    assert ex.element is None
    assert ex.lockmap is not None and "fig-lockmap" in names()
    p = rpam.where("revised-double-shearing", phi=35.0, h=2.0, A=ex.state.A, omega=ex.state.omega)
    assert p.a in ex.lockmap.figure.src_points.data["a"]
    ex.state.h = 1.0  # a built view follows the solves
    p1 = rpam.where("revised-double-shearing", phi=35.0, h=1.0, A=ex.state.A, omega=ex.state.omega)
    assert p1.a in ex.lockmap.figure.src_points.data["a"]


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


def _document_json(doc=None):
    import json
    import re

    if doc is None:
        ex, doc = _opened()
    text = json.dumps(doc.to_json(deferred=False), sort_keys=True)  # binary buffers inline
    ids = {}  # Bokeh's ids count up per process: number them in order of appearance
    text = re.sub(r'"(?:__ref:)?p\d+"', lambda m: ids.setdefault(m.group(0), f'"id{len(ids)}"'), text)
    text = re.sub(r"\b\d{12,}\b", "<python id>", text)  # Panel's link code names objects by id()
    return re.sub(r'"name": "([A-Za-z]+)\d{5}"', r'"name": "\1#"', text)  # Panel's counted names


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
    from rpam_explorer import copies
    from rpam_explorer.plots import Figures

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
    from rpam_explorer import copies, explorer
    from rpam_explorer.plots import Figures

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
                                  c.view.curves["double-shearing"][0].theta_T.filled(np.nan))


def test_figures_copied_or_made_afresh_serialise_the_same_document():
    """A session whose figures are copies (copies.py), already showing the default
    settings' shared solve, has the same document, JSON model for model, as one whose
    figures are made afresh and one whose first solve draws them; and what cannot be copied
    is refused."""
    from bokeh.document import Document
    from bokeh.models import ColumnDataSource, CustomJS, Slider

    from rpam_explorer import copies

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

    from rpam_explorer import panes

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

    from rpam_explorer import panes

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


def test_every_figure_of_every_view_is_shown_by_a_pane_whose_callbacks_name_no_model():
    """panes.Figure skips Panel's rewrite of a figure's id in the code of its CustomJS
    callbacks: every Bokeh pane of every view is one, and no callback code in their figures
    names the figure (Panel's rewrite would leave each as it is)."""
    from bokeh.models import CustomJS
    from panel.pane import Bokeh
    from panel.pane.base import PaneBase

    from rpam_explorer import panes
    from rpam_explorer.explorer import LAZY_TABS

    ex, doc = _opened()
    for _, attr, _ in LAZY_TABS:
        ex.build(attr)
    shown = [p for p in ex.__panel__().select(PaneBase) if isinstance(p, Bokeh)]
    assert len(shown) >= 6  # the explorer's three, the lock map's, calibration's, element's
    js = 0
    for pane in shown:
        assert isinstance(pane, panes.Figure), type(pane)
        for cb in pane.object.select({"type": CustomJS}):
            js += 1
            assert pane.object.ref["id"] not in cb.code
        assert pane.object.document is doc
    assert js >= 2  # the legends' clicks and the element's frames at least


def test_values_given_to_a_model_being_made_are_set_as_bokehs_setattr_sets_them(monkeypatch):
    """defaults._plain: a plain property's value given when a model is made is set as
    Bokeh's ``__set__`` sets it: the same values kept (one equal to the default left unset),
    the same per-instance defaults, containers owned by the model (a later change of one
    reaches the model's callbacks), and every other name through ``setattr`` (its errors
    too)."""
    from bokeh.models import ColumnDataSource, Div, Legend, LegendItem, MultiLine, Slider, TabPanel, Tabs

    from rpam_explorer import defaults

    defaults.cache_stable_defaults()
    fast = defaults._plain

    def made(cls, **kw):
        return cls(**kw)

    cases = [(Slider, dict(start=0, end=1, value=0.5, step=0.1, title="x", css_classes=["a"],
                           margin=(5, 10), width=300, sizing_mode="fixed", visible=True)),
             (Div, dict(text="<b>hi</b>", styles={"color": "red"}, tags=[], name=None)),
             (Legend, dict(items=[LegendItem(label="a")], click_policy="hide", ncols=2)),
             (MultiLine, dict(xs="xs", ys="ys", line_color="color", line_width=2, line_dash="dotted")),
             (ColumnDataSource, dict(data={"x": [1, 2]}, name="src")),
             (Tabs, dict(tabs=[TabPanel(child=Div(), title="t")], active=0))]
    for cls, kw in cases:
        monkeypatch.setattr(defaults, "_plain", lambda c: {})  # every value through setattr
        bokehs = made(cls, **kw)
        monkeypatch.setattr(defaults, "_plain", fast)
        ours = made(cls, **kw)
        assert set(ours._property_values) == set(bokehs._property_values), cls
        assert set(ours._unstable_default_values) == set(bokehs._unstable_default_values), cls
        assert _normal(ours.properties_with_values(include_defaults=False)) == \
            _normal(bokehs.properties_with_values(include_defaults=False)), cls
    assert "visible" not in made(Slider, visible=True)._property_values  # the default: not set
    s = made(Slider, start=0, end=1, value=0.5, css_classes=["a"])
    events = []
    s.on_change("css_classes", lambda attr, old, new: events.append((list(old), list(new))))
    s.css_classes.append("b")
    assert events == [(["a"], ["a", "b"])]
    with pytest.raises(AttributeError, match="unexpected attribute 'no_such'"):
        Slider(no_such=1)


def test_data_spec_values_serialise_as_bokehs_own():
    """defaults._value_checks_once: a data spec's value (a fixed value, a field name, a
    colour, a dict, a value with units) serialises as with Bokeh's own method, and the
    check it keeps per property is made once."""
    from bokeh.core.property.dataspec import DataSpec
    from bokeh.models import Circle, MultiLine, Scatter, Text, VStrip

    from rpam_explorer import defaults

    defaults.cache_stable_defaults()
    ours = DataSpec.to_serializable
    bokehs = ours.__wrapped__
    cases = [(Scatter, "size", 11), (Scatter, "size", "sizes"), (Scatter, "fill_color", "color"),
             (Scatter, "fill_color", "#1f5fa8"), (Scatter, "fill_color", "firebrick"),
             (Scatter, "fill_color", (10, 20, 30)), (MultiLine, "line_color", "color"),
             (MultiLine, "line_width", 2), (MultiLine, "xs", "xs"), (VStrip, "x0", "x0"),
             (VStrip, "fill_alpha", 0.08), (Scatter, "marker", "circle"), (Scatter, "angle", 0.5),
             (Circle, "radius", 3), (Text, "text", "label"), (Scatter, "size", {"field": "s"}),
             (Scatter, "size", {"value": 4}), (Scatter, "fill_color", None)]
    for cls, name, value in cases:
        glyph = cls()
        prop = glyph.lookup(name).property
        a, b = bokehs(prop, glyph, name, value), ours(prop, glyph, name, value)
        assert type(a) is type(b) and a == b, (cls.__name__, name, value, a, b)
    check = Scatter.lookup("size").property._rpam_fixed_value
    ours(Scatter.lookup("size").property, Scatter(), "size", 3)
    assert Scatter.lookup("size").property._rpam_fixed_value is check


def test_cached_bokeh_defaults_serialise_the_same_document():
    """defaults.py remembers Bokeh's immutable property defaults per (property, class): the
    document of a session is the same JSON with it as with Bokeh's own code, and nothing
    cached is mutable (so nothing a session could change is shared). The figures are made
    afresh here (not copied, copies.py), so that each document's every model is made by the
    code compared."""
    from rpam_explorer import copies, defaults

    defaults.uninstall()
    copies.ENABLED = False
    try:
        plain = _document_json()
        assert defaults.cache_stable_defaults() and defaults.cache_stable_defaults()
        first = _document_json()  # fills the cache
        again = _document_json()  # reads it
        assert len(defaults.cached_values()) > 400  # (property, class) pairs of the session's models
        assert all(isinstance(v, (type(None), bool, int, float, str, tuple))
                   for v in defaults.cached_values())
        for other in (first, again):  # (pytest's diff of two 0.2 MB strings takes minutes)
            if other != plain:
                k = next(k for k, (a, b) in enumerate(zip(plain, other)) if a != b)
                pytest.fail(f"differs at {k}: {plain[k - 200:k + 100]!r} / {other[k - 200:k + 100]!r}")
    finally:
        copies.ENABLED = True
        defaults.cache_stable_defaults()


def _made_without_arguments(base, keep=lambda cls: True):
    """One object of each subclass of ``base`` (at any depth) that ``keep`` takes and that
    can be made without arguments (abstract classes and those that need some are left out)."""
    import warnings

    def subclasses(cls):
        for sub in cls.__subclasses__():
            yield sub
            yield from subclasses(sub)

    objects = []
    for cls in dict.fromkeys(subclasses(base)):
        if not keep(cls):
            continue
        try:
            with warnings.catch_warnings():  # deprecated classes say so when made
                warnings.simplefilter("ignore")
                objects.append(cls())
        except Exception:  # abstract, or needs arguments
            continue
    return objects


def test_panels_init_params_read_once_give_panels_values():
    """synced.py: Panel's Syncable._init_params with the synced parameters read once gives
    Panel's values, the same objects in the same order, for every Panel class that uses it
    and can be made without arguments (more than 60), and for the widgets of a session's
    sidebar; a class with its own method keeps it; uninstalling gives Panel's back."""
    from panel.reactive import Syncable

    from rpam_explorer import synced
    from rpam_explorer.workarounds import parts

    assert synced.synced_params_once() and synced.synced_params_once()
    ours = Syncable._init_params
    panels = ours._rpam_original
    assert ours is not panels
    # (a class with its own method, e.g. the panes', keeps it: not compared)
    objects = _made_without_arguments(Syncable, keep=lambda cls: cls._init_params is ours)
    assert len(objects) > 60
    ex = Explorer()
    objects += [part for w in ex.controls.widgets.values() for part in parts(w)]
    for obj in objects:
        a, b = list(ours(obj).items()), list(panels(obj).items())
        assert [k for k, _ in a] == [k for k, _ in b], type(obj)
        assert all(x is y or x == y for (_, x), (_, y) in zip(a, b)), type(obj)
    synced.uninstall()
    try:
        assert Syncable._init_params is panels
    finally:
        synced.synced_params_once()
    assert Syncable._init_params is not panels


def test_a_walk_finds_the_models_bokehs_own_walk_finds_in_its_order():
    """defaults.py's walk (values taken from where a plain descriptor's read takes them,
    immutable defaults skipped) finds the models Bokeh's own walk finds, in the same order:
    over a session's document as opened, after changes that set, replace and empty its
    containers, and for a themed model; a required property left unset is refused as by
    Bokeh."""
    import bokeh.model.util as model_util
    from bokeh.core.property.descriptors import UnsetValueError
    from bokeh.models import Div, Slider
    from bokeh.models.dom import HTML
    from bokeh.themes import Theme

    from rpam_explorer import defaults

    assert defaults.cache_stable_defaults()
    ours = (model_util.visit_immediate_value_references,
            model_util.visit_value_and_its_immediate_references)
    bokehs = (defaults._originals["visit_immediate_value_references"],
              defaults._originals["visit_value_and_its_immediate_references"])
    assert ours[0] is not bokehs[0] and ours[1] is not bokehs[1]

    def walked(*roots, walk):
        model_util.visit_immediate_value_references, model_util.visit_value_and_its_immediate_references = walk
        try:
            return [m.id for m in model_util.collect_models(*roots)]
        finally:
            model_util.visit_immediate_value_references, model_util.visit_value_and_its_immediate_references = ours

    def same(*roots):
        mine = walked(*roots, walk=ours)  # ours first: Bokeh's reads make the lazy containers
        assert mine == walked(*roots, walk=bokehs)
        return mine

    ex, doc = _opened()
    found = same(*doc.roots)
    assert len(found) == len(doc.models) > 250
    ex.state.chi = 5.0  # the eps_v plot made and placed
    ex.state.family = "phi"
    ex.state.models = ["double-shearing"]
    assert len(same(*doc.roots)) > len(found)
    themed = Slider(start=0, end=1, value=0.5, tags=[Div(text="in a list")])
    Theme(json={"attrs": {"Slider": {"title": "themed"}}}).apply_to_model(themed)
    assert len(same(themed)) == 2
    unset = HTML()
    unset.properties_with_values(include_defaults=False, include_undefined=True)  # holds Undefined
    for walk in (ours, bokehs):
        with pytest.raises(UnsetValueError):
            walked(unset, walk=walk)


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


def test_design_modifiers_once_per_class_are_panels(tmp_path):
    """modifiers.py: the design modifiers kept per (design, component class, theme class)
    are Panel's, for every Panel component class that can be made without arguments (more
    than 100) under every design and theme Panel has, served or not; each call hands out a
    new dict and stylesheet list; a theme with a stylesheet of its own gets Panel's method;
    a session's document is the same JSON with it as without."""
    from bokeh.document import Document
    from panel.io.state import set_curdoc
    from panel.theme import THEMES, Bootstrap, Design, Fast, Material, Native
    from panel.viewable import Viewable

    from rpam_explorer import modifiers

    assert modifiers.modifiers_once_per_class() and modifiers.modifiers_once_per_class()
    ours = Design._get_modifiers.__func__
    panels = ours._rpam_original
    assert ours is not panels

    objects = _made_without_arguments(Viewable)
    assert len(objects) > 100
    compared = 0

    class Served(Document):  # what _get_modifiers asks of a served session's document
        session_context = object()

    served = Served()
    for design in (Design, Native, Bootstrap, Material, Fast):
        for theme in THEMES.values():
            for doc in (None, served):
                with set_curdoc(doc) if doc is not None else contextlib.nullcontext():
                    for obj in objects:
                        for isolated in (True, False):
                            a = ours(design, obj, theme(), isolated)
                            b = panels(design, obj, theme(), isolated)
                            assert a == b, (design, type(obj), theme, isolated)
                            c = ours(design, obj, theme(), isolated)
                            assert c == a and c[0] is not a[0]
                            if "stylesheets" in a[0]:
                                assert c[0]["stylesheets"] is not a[0]["stylesheets"]
                            compared += 1
    assert compared > 4000
    (tmp_path / "own.css").write_text(":host { color: #123456; }")
    own = Native._themes["default"](css=str(tmp_path / "own.css"))
    n = len(ours._rpam_cache)
    ours(Native, objects[0], own, True)
    assert len(ours._rpam_cache) == n  # not kept
    with_it = _document_json()
    modifiers.uninstall()
    try:
        assert Design._get_modifiers.__func__ is panels
        assert _document_json() == with_it
    finally:
        assert modifiers.modifiers_once_per_class()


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

    from rpam_explorer import hoisted
    from rpam_explorer.unvalidated import unvalidated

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
    from rpam_explorer import hoisted

    hoisted.hoist_imports()
    ours = _document_json()
    hoisted.uninstall()
    try:
        theirs = _document_json()
    finally:
        hoisted.hoist_imports()
    assert ours == theirs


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

    from rpam_explorer.unvalidated import steps_unvalidated, unvalidated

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


def test_bokehs_theme_and_override_lookups_answer_as_bokehs_own():
    """defaults.py: HasProps.themed_values read from the instance's dict, each class's
    overridden defaults merged once and handed out read-only, and whether a property's
    default is made per instance answered once per (property, class), give what Bokeh's own
    methods give: for every Bokeh and Panel model class (every property of each that can be
    made without arguments), and for a model with a theme applied, one whose theme is taken
    away, and one never themed."""
    import types
    import warnings

    from bokeh.core.has_props import HasProps
    from bokeh.core.property.descriptors import PropertyDescriptor
    from bokeh.models import Slider
    from bokeh.themes import Theme

    from rpam_explorer import defaults

    assert defaults.cache_stable_defaults()
    original = defaults._originals["_overridden_defaults"]
    classes = list(HasProps.model_class_reverse_map.values())
    assert len(classes) > 300
    for cls in classes:
        merged = cls._overridden_defaults()
        assert isinstance(merged, types.MappingProxyType) and dict(merged) == original(cls), cls
        assert cls._overridden_defaults() is merged  # merged once
    with pytest.raises(TypeError):
        merged["x"] = 1  # read-only: nothing a session could change is shared
    unstable = defaults._originals["has_unstable_default"]
    answered = 0
    for cls in classes:  # whether a default is made afresh per instance: per (property, class)
        try:
            with warnings.catch_warnings():  # deprecated models say so when made
                warnings.simplefilter("ignore")
                obj = cls()
        except Exception:  # a class that needs arguments (or is abstract) is not made
            continue
        for name in cls.properties(_with_props=True):
            desc = cls.lookup(name)
            if not isinstance(desc, PropertyDescriptor):  # an alias asks the property it names
                continue
            assert desc.has_unstable_default(obj) == bool(unstable(desc, obj)), (cls, name)
            answered += 1
    assert answered > 5000
    themed = defaults._originals["themed_values"]
    plain, s = Slider(start=0, end=1, value=0.5), Slider(start=0, end=1, value=0.5)
    Theme(json={"attrs": {"Slider": {"bar_color": "#123456"}}}).apply_to_model(s)
    assert s.themed_values() == themed(s) == {"bar_color": "#123456"} and s.bar_color == "#123456"
    assert plain.themed_values() is None and themed(plain) is None
    s.apply_theme({})  # taken away
    assert s.themed_values() is None and themed(s) is None and s.bar_color == plain.bar_color
    defaults.uninstall()
    try:
        assert HasProps.themed_values is themed and HasProps.__dict__["_overridden_defaults"].__func__ is original
        assert dict(Slider._overridden_defaults()) == original(Slider)
        assert PropertyDescriptor.has_unstable_default is unstable
    finally:
        defaults.cache_stable_defaults()


def _normal(value):
    """A property value with its models as their class names (ids differ between runs)."""
    from bokeh.core.has_props import HasProps

    if isinstance(value, HasProps):
        return ("model", type(value).__name__)
    if isinstance(value, dict):
        return ("dict", sorted((repr(k), _normal(v)) for k, v in value.items()))
    if isinstance(value, (list, tuple, set)):
        items = [_normal(v) for v in value]
        return (type(value).__name__, sorted(items, key=repr) if isinstance(value, set) else items)
    return ("value", repr(value))


def _models_made(cls):
    import warnings

    try:
        with warnings.catch_warnings():  # deprecated models say so when made
            warnings.simplefilter("ignore")
            return cls()
    except Exception:  # a class that needs arguments (or is abstract) is not made
        return None


def _what_bokeh_sees(classes):
    """For each class that can be made without arguments, made fresh: what it serialises
    (include_defaults False and True, and with unset properties), every property's value,
    which models a walk finds, and what it serialises after one of its empty containers (its
    tags) is changed in place. A required property left unset: Bokeh's refusal, as text."""
    import warnings

    from bokeh.core.property.descriptors import UnsetValueError
    from bokeh.model import Model
    from bokeh.model.util import collect_models

    def attempt(fn):
        try:
            return fn()
        except UnsetValueError as exc:
            return ("unset", str(exc).split(".", 1)[-1])  # (the model's id differs)

    def seen(obj):
        sent = obj.properties_with_values
        got = [attempt(lambda: sorted(sent(include_defaults=False, include_undefined=True))),
               attempt(lambda: _normal(sent(include_defaults=False))),
               attempt(lambda: sorted(type(m).__name__ for m in collect_models(obj)))
               if isinstance(obj, Model) else None]
        got += [(k, attempt(lambda: _normal(getattr(obj, k)))) for k in sorted(obj.properties())]
        if "tags" in obj.properties():
            obj.tags.append("x")
            got.append(attempt(lambda: _normal(sent(include_defaults=False))))
        got.append(attempt(lambda: _normal(sent(include_defaults=True))))
        return got

    result = {}
    for cls in classes:
        obj = _models_made(cls)
        if obj is not None:
            with warnings.catch_warnings():  # deprecated properties say so when read
                warnings.simplefilter("ignore")
                result[cls] = seen(obj)
    return result


def test_empty_container_defaults_made_when_read_serialise_and_walk_as_bokehs_own():
    """defaults.py makes an empty list, dict or set default when it is first read, serialises
    only the properties that are set (or made per instance, themed or required), and a walk
    skips the empty containers not yet made: for every Bokeh and Panel model class, made
    fresh, what it serialises (with and without defaults), every property's value, which
    models a walk finds, and a change in place of an empty container are what Bokeh's own
    code gives; a required property left unset is refused as by Bokeh; and uninstalling
    gives Bokeh's methods back."""
    import bokeh.model.util as model_util
    from bokeh.core.has_props import HasProps
    from bokeh.models import GlyphRenderer

    from rpam_explorer import defaults

    classes = list(HasProps.model_class_reverse_map.values())
    defaults.uninstall()
    try:
        bokeh_init = HasProps.__init__
        bokeh_query = HasProps.query_properties_with_values
        bokeh_walk = model_util.visit_immediate_value_references
        plain = _what_bokeh_sees(classes)
        assert defaults.cache_stable_defaults()
        assert HasProps.__init__ is not bokeh_init
        assert model_util.visit_immediate_value_references is not bokeh_walk
        ours = _what_bokeh_sees(classes)
        assert len(plain) > 250 and ours.keys() == plain.keys()
        refused = plain[GlyphRenderer][1]  # a renderer with no glyph nor source: refused
        assert refused[0] == "unset" and ours[GlyphRenderer][1] == refused
        for cls in plain:
            assert ours[cls] == plain[cls], cls
        lazy = [name for cls in plain for name in defaults._plans.get(cls, ((), ()))[1]]
        assert len(lazy) > 1000 and "tags" in lazy and "css_classes" in lazy  # the containers left for later
        defaults.uninstall()
        assert HasProps.__init__ is bokeh_init and HasProps.query_properties_with_values is bokeh_query
        assert model_util.visit_immediate_value_references is bokeh_walk
    finally:
        defaults.cache_stable_defaults()


def test_pi_multiples_are_shown_beside_A_and_omega(ex):
    from rpam_explorer.controls import pi_multiple

    assert pi_multiple(0.04 * math.pi) == "0.04" and pi_multiple(0.1 * math.pi) == "0.1"
    assert pi_multiple(0.125) is None and pi_multiple(0.04 * math.pi + 1e-9) is None
    assert pi_multiple(0.0) is None
    assert ex.controls.pi_text["A"].object == "<p>= 0.04π 1/s</p>"
    ex.state.A = 0.2
    assert ex.controls.pi_text["A"].object == ""
    assert ex.controls.widgets["A"].format == "0.0000" and ex.state.A == 0.2  # shown rounded, kept exact


def test_projector_layout_puts_the_two_curve_plots_side_by_side(ex):
    ex.__panel__()
    top, bottom = ex.curves._rows
    assert [p.object for p in top.objects] == [ex.figures.strain, ex.figures.theta]
    ex.state.layout = "presentation"
    assert [p.object for p in top.objects] == [ex.figures.theta, ex.figures.dev] and bottom.objects == []
    assert ex.figures.theta.height == 470 and not ex.curves.show_controls.value
    assert ex.figures.theta.xaxis[0].axis_label_text_font_size == "16px"
    ex.state.layout = "full"
    assert [p.object for p in top.objects] == [ex.figures.strain, ex.figures.theta]
    assert ex.figures.theta.height == 380 and ex.curves.show_controls.value


def test_a_guided_tour_makes_each_steps_settings_and_shows_rpams_claim(ex):
    """The tour panel is one button until pressed; each step's settings reach the session
    state and the plots, and its claim is rpam.evaluate's, with rpam's numbers."""
    import html

    from rpam_explorer.tours_view import explorer_settings

    tp = ex.curves.tours
    assert not tp._built
    tp.button.clicks += 1  # shows the tour (built now) and starts the first
    assert tp._built and tp.area.visible
    tour = rpam.get_tour(tp.pick.value)
    for k, step in enumerate(tour.steps):
        claim = tp.go(k)
        want = explorer_settings(step)
        for name, value in want.items():
            got = getattr(ex.state, name)
            assert (list(got) if name == "models" else got) == value, (step.title, name)
        assert claim.holds and claim.text == rpam.evaluate(step).text
        assert html.escape(claim.text) in tp.text.object
        assert f"step {k + 1} of {len(tour.steps)}" in tp.text.object
    assert tp.next.disabled and not tp.back.disabled
    tp.start("fig2b")
    assert ex.state.family == "phi" and ex.view.family == "phi"
    assert tp.back.disabled


def test_chi_makes_the_eps_v_plot_when_first_set_and_goes_in_the_link(ex):
    """chi > 0: the dilatant models' eps_v (rpam's, eq 17a) in a plot built then; chi = 0
    hides it; a chi >= phi is refused next to its box with the solver's message."""
    assert ex.curves.volume is None
    ex.state.chi = 5.0
    v = ex.curves.volume
    assert v is not None and ex.curves._volume_row.visible
    want = rpam.solve("revised-double-shearing", phi=35.0, h=2.0, chi=5.0)
    k = [lab.startswith("Revised") for lab in v.src.data["label"]].index(True)
    np.testing.assert_array_equal(v.src.data["ys"][k], np.asarray(want.eps_v))
    assert query.write(ex.settings()).count("chi=5.0") == 1
    ex.state.chi = 0.0
    assert not ex.curves._volume_row.visible and v.src.data["xs"] == []
    ex.state.chi = 40.0
    assert "chi = 40.0 is not allowed: 0 <= chi < phi" in ex.controls.messages["chi"].object
    back = Explorer(session_args={"chi": [b"5"]})
    assert back.state.chi == 5.0 and back.curves.volume is not None
    # its row, made then, is the main column's last, whether made before or after the layout
    assert ex.__panel__()[0][1].objects[-1] is ex.curves._volume_row
    late = Explorer()
    main = late.__panel__()[0][1]
    assert late.curves._volume_row is None and late.curves._rows[1] in main.objects
    late.state.chi = 5.0
    assert main.objects[-1] is late.curves._volume_row and late.curves._volume_row.visible
