"""The explorer's views without a server: what their panes and figures show (readouts,
messages, legends, markers, shading), and how they are laid out and built when first needed.
"""

import html
import math
import re

import numpy as np
import pytest

import rpam

pytest.importorskip("panel")
from rpam_explorer import Explorer  # noqa: E402
from rpam_explorer.views.plots import MODEL_ORDER  # noqa: E402
from ._helpers import _opened, _text_of  # noqa: E402


def _plot(pane):
    """The figure a plot's pane shows (the θ_T–θ_D and i plots sit over their legend's
    figure, plots.key_figure)."""
    obj = pane.object
    return obj.children[0] if hasattr(obj, "children") else obj


def test_the_more_settings_are_built_when_first_opened_or_needed():
    """Duration, integration, curve family and readout window: not built when a session
    opens (their settings are the state's all the same), built under the toggle when it is
    first opened, hidden and shown again by it; a message for one of them (a link's bad
    value) builds and opens them, the message beside its control."""
    from rpam_explorer.views.controls import MORE_WIDGETS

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
    from rpam_explorer.views.curves import paragraph as _paragraph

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


def test_time_cursor_moves_the_markers(ex):
    ex.state.cursor = 50
    t = ex.view.params["t_end"] * 50 / 200
    r = rpam.solve("double-shearing", phi=35.0)
    s = rpam.state_at(r, t)
    assert s["theta_T"] in ex.figures.src_theta_now.data["y"]
    assert ex.figures.src_strain_now.data["x"][0] == s["E_alpha"]
    assert ex.figures.span_i.location == s["t"]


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
    for fig, stand_ins in ((f.theta_key, [*f.legend_theta.values(), f.legend_none_theta]),
                           (f.i_key, [*f.legend_i.values(), f.legend_none_i, f.legend_bounds])):
        assert len({id(r.data_source) for r in stand_ins}) == 1
        assert len({id(r.view) for r in stand_ins}) == len(stand_ins)
        assert stand_ins[0].data_source.data["x0"][0] != stand_ins[0].data_source.data["x0"][0]  # NaN
    for r in [*f.r_theta.values(), *f.r_i.values()]:
        assert r.nonselection_glyph == "auto"
    # the legends and their stand-ins in their own figures: a plot's repaint draws neither
    for fig, key, legend in ((f.theta, f.theta_key, f.theta_legend), (f.dev, f.i_key, f.i_legend)):
        assert not fig.legend and list(key.legend) == [legend]
        assert {id(r) for item in legend.items for r in item.renderers} <= {id(r) for r in key.renderers}
        assert not {id(r) for r in key.renderers} & {id(r) for r in fig.renderers}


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


def test_pi_multiples_are_shown_beside_A_and_omega(ex):
    from rpam_explorer.views.controls import pi_multiple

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
    assert [_plot(p) for p in top.objects] == [ex.figures.strain, ex.figures.theta]
    ex.state.layout = "presentation"
    assert [_plot(p) for p in top.objects] == [ex.figures.theta, ex.figures.dev] and bottom.objects == []
    assert ex.figures.theta.height == 410 and not ex.curves.show_controls.value
    assert ex.figures.theta.xaxis[0].axis_label_text_font_size == "16px"
    ex.state.layout = "full"
    assert [_plot(p) for p in top.objects] == [ex.figures.strain, ex.figures.theta]
    assert ex.figures.theta.height == 380 and ex.curves.show_controls.value


def test_phone_and_tablet_layouts_are_one_column_with_a_drawer(ex):
    ex.__panel__()
    outer, main, side = ex.curves._outer, ex.curves._main, ex.curves._sidebar
    w = ex.controls.widgets
    for layout in ("phone", "tablet"):
        ex.state.layout = layout
        assert outer.objects == [main] and side in main.objects  # the sidebar in the one column
        assert main.objects.index(side) == main.objects.index(ex.curves._presets) + 1
        top, bottom = ex.curves._rows
        assert [_plot(p) for p in top.objects] == [ex.figures.theta]
        assert [_plot(p) for p in bottom.objects] == [ex.figures.dev]
        # the drawer folded: phi, h and theta0 shown, every other control hidden
        shown = [o for o in side.objects if o.visible]
        assert shown == [w["phi"], w["h"], w["theta0"]] and not ex.curves.show_controls.value
        assert ex.figures.theta.toolbar.active_drag is None  # a finger's drag scrolls the page
        assert ex.figures.theta.xaxis[0].major_label_text_font_size == "14px"
        ex.curves.show_controls.value = True  # the drawer opened
        assert all(o.visible for o in side.objects if o is not ex.controls.more_area)
        ex.curves.show_controls.value = False
    assert ex.figures.theta.height == 410  # the tablet's plots as the projector's
    ex.state.layout = "phone"
    assert ex.figures.theta.height == 390 and ex.figures.theta_legend.ncols == 1  # a phone held sideways
    ex.state.layout = "full"
    assert outer.objects == [side, main] and side not in main.objects
    assert all(o.visible for o in side.objects if o is not ex.controls.more_area) and side.visible
    assert ex.figures.theta.toolbar.active_drag == "auto" and ex.figures.theta.height == 380


def test_the_plots_in_words_and_the_data_table_are_rpams(ex):
    ex.__panel__()
    words = rpam.describe_plots(ex.view, "t")
    assert all(html.escape(words[k]) in ex.curves.alt.object for k in words)
    ex.state.h = 0.5
    assert html.escape(rpam.describe_plots(ex.view, "t")["theta"]) in ex.curves.alt.object
    ex.curves.table_toggle.value = True
    r = ex.view.result("revised-double-shearing")
    table = ex.curves.table.object
    assert ex.curves.table.visible and "<caption>Revised double-shearing</caption>" in table
    assert f"<td>{float(r.theta_T[-1]):.4g}</td>" in table and f"<td>{float(r.t[-1]):.4g}</td>" in table


def test_the_page_sheet_mends_panels_text_colours_from_each_roots_first_frame():
    """views/a11y.py CSS, adopted by every shadow root as it is made (PAGE_TEMPLATE): code
    text #1d3f73 (10.4:1 on white, against Panel's --code-text-color #82aaff, 2.3:1) and a
    warning Alert's #664d03 (7.2:1 on #fff3cd). Once, in CI, axe read a Lock map tab drawn
    before the document-ready walk had added the sheet; the browser check is test_a11y."""
    import json

    from rpam_explorer.views import a11y

    assert "code { color: #1d3f73; }" in a11y.CSS and ".alert-warning { color: #664d03 !important; }" in a11y.CSS
    head = a11y.PAGE_TEMPLATE
    assert head.index("A.sheet.replaceSync(" + json.dumps(a11y.CSS) + ");") < head.index(
        "Element.prototype.attachShadow = function (init) {")


def test_a_session_opened_in_one_column_puts_the_strain_path_in_the_page_when_asked(monkeypatch):
    """views/curves.py: served in the phone or tablet layout, the strain path (below the
    fold there) is a slot until the page's script presses its button (scrolled near it);
    then its figure takes the slot's place, once. Opened in the full layout, or not served,
    or moved to the full layout before, the figure is there at once."""
    from bokeh.document import Document

    from rpam_explorer.views import curves

    monkeypatch.setattr(curves, "served", lambda: True)
    for layout in ("phone", "tablet"):
        ex = Explorer({"layout": [layout]})
        doc = Document()
        doc.add_root(ex.__panel__().get_root(doc))
        strain = ex.figures.strain
        assert strain.document is None  # not in the page
        slot = ex.curves._strain_slot
        extra = ex.curves._extra.objects
        assert slot in extra and extra.index(slot) == extra.index(ex.curves.readout) + 1
        assert slot.height == strain.height  # holds the figure's place
        button = slot.objects[0]
        assert (getattr(button, "label", None) or button.name) == "Show the strain path"
        button.clicks += 1  # as the page's script (STRAIN_LATER) presses it
        extra = ex.curves._extra.objects
        assert slot not in extra and _plot(ex.curves._panes["strain"]) is strain
        assert ex.curves._panes["strain"] in extra and strain.document is doc
        ex.state.layout = "full"
        ex.state.layout = layout
        assert ex.curves._panes["strain"] in ex.curves._extra.objects
    ex = Explorer({"layout": ["phone"]})  # moved to the full layout before the page was scrolled
    doc = Document()
    doc.add_root(ex.__panel__().get_root(doc))
    ex.state.layout = "full"
    assert ex.figures.strain.document is doc and _plot(ex.curves._rows[0].objects[0]) is ex.figures.strain
    ex.state.layout = "phone"
    assert ex.curves._panes["strain"] in ex.curves._extra.objects
    monkeypatch.setattr(curves, "served", lambda: False)  # a notebook's explorer: at once
    ex = Explorer({"layout": ["phone"]})
    doc = Document()
    doc.add_root(ex.__panel__().get_root(doc))
    assert ex.curves._strain_slot is None and ex.figures.strain.document is doc
