"""The explorer's session without a server: settings in, one solve of rpam per change, the
data the plots read out, the CSV, the presets, the link and the guided tours.

The Explorer is built directly (as a served session builds it); the Bokeh sources it
fills are what the browser draws, so checking them checks the plots.
"""

import math

import numpy as np
import pytest

import rpam

pytest.importorskip("panel")
from rpam_explorer import Explorer, query  # noqa: E402
from rpam_explorer.views.curves import PRESET_NAMES  # noqa: E402
from rpam_explorer.views.plots import MODEL_ORDER  # noqa: E402
from ._helpers import _text_of, drawn, ys  # noqa: E402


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
    # the solver's samples, thinned for display (thinning.py): a subset, never new values
    x, y = drawn(ds.theta_D, ds.theta_T)
    assert np.array_equal(ys(ex, "double-shearing"), y)
    assert np.array_equal(ex.figures.src_theta["double-shearing"].data["xs"][0], x)
    assert np.array_equal(ys(ex, "double-shearing", plot="i"), drawn(ds.t, ds.i)[1])
    assert np.isin(y, ds.theta_T).all() and y[0] == ds.theta_T[0] and y[-1] == ds.theta_T[-1]
    assert np.array_equal(ex.figures.src_E.data["x"], ds.E_alpha)
    assert np.array_equal(ex.figures.src_D.data["y"], ds.D_beta)
    # Cosserat at phi = 35: gaps (NaN) where there is no real solution, and a note on the plot
    cs = rpam.solve("cosserat", phi=35.0)
    y = ys(ex, "cosserat")
    assert np.array_equal(y, drawn(cs.theta_D, cs.theta_T)[1], equal_nan=True)
    assert np.isnan(y).any() and (~cs.valid).any()
    assert "no real solution" in ex.figures.note_theta.text
    assert "no real solution" in ex.figures.note_i.text
    # the band and its +/- phi/2 bounds
    fr = rpam.solve("free-rotating", phi=35.0)
    assert np.allclose(np.max(ys(ex, "free-rotating", plot="i")), 17.5)
    upper = ys(ex, "free-rotating")[: ys(ex, "free-rotating").size // 2]
    assert np.isin(upper, fr.theta_T_upper).all() and upper[0] == fr.theta_T_upper[0]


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
    want = rpam.solve("revised-double-shearing", phi=30.0, h=2.0)
    assert np.array_equal(after, drawn(want.theta_D, want.theta_T)[1])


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


def test_a_guided_tour_makes_each_steps_settings_and_shows_rpams_claim(ex):
    """The tour panel is one button until pressed; each step's settings reach the session
    state and the plots, and its claim is rpam.evaluate's, with rpam's numbers."""
    import html

    from rpam_explorer.views.tours import explorer_settings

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
