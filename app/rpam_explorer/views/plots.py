"""The explorer's three Bokeh figures, built once per session and updated in place.

Every number drawn comes from an :class:`rpam.Exploration` (and :func:`rpam.state_at` for
the time cursor, an :class:`rpam.Measured` for the data tab's points): this module only
arranges rpam's arrays into column data.
Updating replaces ``ColumnDataSource.data`` (and a few label texts); the figures and their
ranges are never rebuilt, so a user's zoom is kept until they press reset.
"""

from __future__ import annotations

import numpy as np
from bokeh.core.properties import value
from bokeh.models import (AllIndices, AllLabels, BasicTicker, BasicTickFormatter, ColumnDataSource, CustomJS,
                          Grid, HoverTool, Legend, LegendItem, Line, LinearAxis, LinearScale, MultiLine,
                          Column, Patches, Range1d, Scatter, Span, Title, UnionRenderers, VStrip)
from bokeh.plotting import figure

import rpam

from ..patches import copies
from ..steps import Steps
from .ranges import ZoomWatch, extent, set_range, sticky_range
from .thinning import thin, thin_band

#: Drawing order of the models.
MODEL_ORDER = ("double-shearing", "revised-double-shearing", "cosserat", "coaxial", "free-rotating")
#: Each model's colour: five of Okabe & Ito's colour-universal palette (2008), the five of its
#: eight with a contrast of at least 3:1 on the plots' white (WCAG 1.4.11; its orange, sky blue
#: and yellow have 1.3-2.3:1). tests/app/test_palette.py checks every pair apart under simulated
#: deuteranopia, protanopia and tritanopia (the previous palette's double-shearing blue and
#: free-rotating purple were 2.9 CIEDE2000 apart under protanopia).
COLOURS = {
    "double-shearing": "#0072b2",  # blue
    "revised-double-shearing": "#d55e00",  # vermillion
    "cosserat": "#009e73",  # bluish green
    "coaxial": "#000000",  # black
    "free-rotating": "#cc79a7",  # reddish purple (the band's fill and outline)
}
#: Each model's dash pattern (Bokeh line_dash, on/off px at line width 2), in its lines and its
#: legend icons, so that colour is not the only cue: no two alike, nor one a shift of another
#: (Bokeh's "dotdash" and "dashdot" are; tests/app/test_palette.py).
DASHES = {
    "double-shearing": [],  # solid
    "revised-double-shearing": [10, 4],  # long dashes
    "cosserat": [10, 3, 2, 3],  # dash-dot
    "coaxial": [2, 3],  # dotted
    "free-rotating": [6, 2, 2, 2, 2, 2],  # dash-dot-dot (the band's outline)
}
#: Each model's marker where a model is one point (the lock map).
MARKERS = {"double-shearing": "circle", "revised-double-shearing": "square", "cosserat": "diamond",
           "coaxial": "triangle", "free-rotating": "inverted_triangle"}
#: A family's darkest curve: the model's colour at this share of its luminance (see shades).
DIMMEST = 0.3
SYMBOLS = {"theta0": "θ_T⁰ [°]", "phi": "φ [°]", "h": "h [-]"}
_UNITS = {"theta0": ("θ_T⁰", "°"), "phi": ("φ", "°"), "h": ("h", "")}


def family_text(name, value):
    """'θ_T⁰ = 22.5°', 'φ = 10°', 'h = 1.5'."""
    sym, unit = _UNITS[name]
    return f"{sym} = {value:g}{unit}"
X_AXES = {"t": "t [s]", "theta_D": "θ_D [°]"}
#: Sizes of the figures: the default layout, and the projector's (1280×720, larger type).
NORMAL = {"height": 380, "title": "13px", "label": "13px", "ticks": "11px", "legend": "11px"}
PRESENT = {"height": 410, "title": "17px", "label": "16px", "ticks": "14px", "legend": "14px"}
PHONE = {"height": 390, "title": "15px", "label": "14px", "ticks": "14px", "legend": "14px", "ncols": 1}
NO_NOTE = "\u00a0"  # the text of the plots' note line when there is no note


def _linear(colour):
    """'#rrggbb' as linear-light RGB in [0, 1] (the sRGB transfer function undone)."""
    c = np.array([int(colour[k:k + 2], 16) for k in (1, 3, 5)]) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _srgb(linear):
    c = np.clip(linear, 0.0, 1.0)
    c = np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)
    return "#" + "".join(f"{round(float(v) * 255):02x}" for v in c)


def shades(model, n):
    """n colours for the curves of one model, dark to light: its colour dimmed in linear light
    (its chromaticity kept) from DIMMEST of its luminance to the colour itself, evenly in
    lightness (the cube root of luminance, as CIE L*). Darker only: each shade has at least
    the colour's own contrast on white (>= 3:1); one curve is the colour itself."""
    base = COLOURS[model]
    if n <= 1:
        return [base] * n
    lo = DIMMEST ** (1 / 3)
    lin = _linear(base)
    return [_srgb(lin * (lo + (1 - lo) * k / (n - 1)) ** 3) for k in range(n)]


def _empty_lines():
    return {"xs": [], "ys": [], "color": [], "value": [], "label": []}


def _empty_patches():
    return {"xs": [], "ys": [], "color": [], "value": [], "label": []}


def _polygon(x, lower, upper):
    x = np.asarray(x, dtype=float)
    return np.concatenate([x, x[::-1]]), np.concatenate([np.asarray(upper), np.asarray(lower)[::-1]])


def _masked(a):
    """A masked array as floats with NaN where masked (Bokeh draws a gap there)."""
    return np.ma.filled(np.ma.asarray(a, dtype=float), np.nan)


def curve_label(view, model, r):
    spec = rpam.MODELS[model]
    if view.family and rpam.depends_on(model, view.family) and len(view.curves[model]) > 1:
        return f"{spec.title}, {family_text(view.family, r.params[view.family])}"
    return spec.title


def _lines(view, model, curve):
    """Column data of one model's curves: ``curve(r)`` gives each result's (x, y) as drawn,
    thinned for display (thinning.py; the CSV has every sample)."""
    batch = view.curves.get(model)
    out = _empty_lines()
    if batch is None:
        return out
    for r, c in zip(batch, shades(model, len(batch))):
        x, y = curve(r)
        out["xs"].append(x)
        out["ys"].append(y)
        out["color"].append(c)
        out["value"].append(_family_value(view, model, r))
        out["label"].append(curve_label(view, model, r))
    return out


def theta_data(view, model):
    """Column data of the theta_T - theta_D plot for one model (lines, or band polygons)."""
    def curve(r):
        if r.is_band:
            return _polygon(*thin_band(r.theta_D, r.theta_T_lower, r.theta_T_upper))
        return thin(r.theta_D, _masked(r.theta_T))

    return _lines(view, model, curve)


def _family_value(view, model, r):
    if view.family and rpam.depends_on(model, view.family):
        return float(r.params[view.family])
    return float("nan")


def _x(r, x_axis):
    return np.asarray(r.t if x_axis == "t" else r.theta_D)


def i_data(view, model, x_axis):
    """Column data of the i plot for one model (lines, or the band's +/- phi/2 polygons)."""
    def curve(r):
        if r.is_band:
            return _polygon(*thin_band(_x(r, x_axis), *rpam.band_deviation(r)))
        return thin(_x(r, x_axis), _masked(r.i))

    return _lines(view, model, curve)


def bounds_data(view, x_axis):
    """The +/- phi/2 bounds of i (free-rotating band, eq 23) as dashed lines."""
    out = _empty_lines()
    for r in view.bounds:
        x, lo, hi = thin_band(_x(r, x_axis), *rpam.band_deviation(r))  # for display (thinning.py)
        label = f"±φ/2, φ = {r.params['phi']:g}°"
        for y in (lo, hi):
            out["xs"].append(x)
            out["ys"].append(np.asarray(y))
            out["color"].append("#888888")
            out["value"].append(float(r.params["phi"]))
            out["label"].append(label)
    return out


#: The strain-path plot's title per flow (the RPAM field's path is the paper's two circles).
STRAIN_TITLES = {"rpam": "Strain path (eq 13): E circle and D circle",
                 "simple-shear": "Strain path: simple shear (E and D)",
                 "pure-shear": "Strain path: pure shear (E and D)",
                 "cyclic-simple-shear": "Strain path: cyclic simple shear (E and D)",
                 "table": "Strain path: the table's L(t) (E and D)"}


def strain_title(flow):
    return STRAIN_TITLES.get(flow, "Strain path (E and D)")


def flow_key(view):
    """What the strain path of ``view`` depends on: its flow, the flow's parameters (a
    table by its SHA-256) and the times."""
    r = view.flow
    p = r.params
    return (r.flow, *(p.get(k) for k in ("A", "omega", "gamma_dot", "rate", "angle", "gamma_amplitude",
                                          "shape", "flow_file_sha256")), p["t_end"], r.t.size)


def strain_data(view):
    r = view.flow
    return {
        "E": {"x": np.asarray(r.E_alpha), "y": np.asarray(r.E_beta)},
        "D": {"x": np.asarray(r.D_alpha), "y": np.asarray(r.D_beta)},
    }


def _runs(x, bad):
    """(first, last) x of each run of True in ``bad``."""
    bad = np.asarray(bad, dtype=bool)
    if not bad.any():
        return [], []
    edges = np.diff(np.concatenate([[0], bad.astype(int), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return list(np.asarray(x)[starts]), list(np.asarray(x)[stops])


def no_solution_data(view, x_axis=None):
    """Strips where a model has no real solution (the Cosserat-type model for phi > 30 deg),
    in theta_D (x_axis None) or in the i plot's x."""
    out = {"x0": [], "x1": []}
    for model in MODEL_ORDER:
        for r in view.curves.get(model, ()):
            if r.is_band or r.success:
                continue
            x = np.asarray(r.theta_D) if x_axis is None else _x(r, x_axis)
            a, b = _runs(x, ~r.valid)
            out["x0"] += a
            out["x1"] += b
    return out


def cursor_data(view, t, x_axis):
    """Markers at time t: the strain-path points, and every curve's (theta_D, theta_T), (x, i)."""
    s = rpam.state_at(view.flow, t)
    strain = {"x": [s["E_alpha"], s["D_alpha"]], "y": [s["E_beta"], s["D_beta"]],
              "color": ["#000000", "#b22222"], "label": ["E", "D"]}
    th = {"x": [], "y": [], "color": []}
    ii = {"x": [], "y": [], "color": []}
    for model in MODEL_ORDER:
        batch = view.curves.get(model)
        if batch is None or model == "free-rotating":
            continue
        for r, c in zip(batch, shades(model, len(batch))):
            v = rpam.state_at(r, t)
            if v["theta_T"] is None:
                continue
            th["x"].append(v["theta_D"])
            th["y"].append(v["theta_T"])
            th["color"].append(c)
            ii["x"].append(v["t"] if x_axis == "t" else v["theta_D"])
            ii["y"].append(v["i"])
            ii["color"].append(c)
    x_now = s["t"] if x_axis == "t" else s["theta_D"]
    return strain, th, ii, s["theta_D"], x_now, s


def stand_in_source(**kw):
    """The one source every legend stand-in of a figure draws from: one empty line (for
    the line and patch glyphs) and one strip of no width at no place (NaN), so that each
    glyph's icon is drawn and nothing is drawn on the plot."""
    return ColumnDataSource({"xs": [[]], "ys": [[]], "x0": [float("nan")], "x1": [float("nan")]}, **kw)


def key_figure(name):
    """A figure that holds only a legend (added "below" its frame of 1 px, no axis, no
    tool), to be placed under the plot whose renderers the legend's stand-ins stand for.

    In its own figure a legend is drawn when its items change, not with every new curve:
    BokehJS lays out and measures a legend each time its plot is painted (Bokeh 3.7+ draws
    legends in HTML: a style sheet replaced and the page's layout read, twice per change),
    and a slider step repaints both plots (benchmarks/latency.py --cpu-throttle 4)."""
    return figure(name=name, sizing_mode="stretch_width", frame_height=1, min_border=0,
                  toolbar_location=None, tools="", x_axis_type=None, y_axis_type=None,
                  x_range=Range1d(0, 1), y_range=Range1d(0, 1), outline_line_color=None,
                  title=None, margin=(0, 0, 6, 0), css_classes=[f"rpam-{name}"])


def legend_stand_in(fig, real, source, colour=None):
    """A renderer of ``fig`` drawn only in a legend, standing in for ``real``.

    Bokeh rebuilds a legend's items (their HTML and one canvas per item) on every change
    of any model its items reach, the plotted data included, which made each update of a
    plot redraw its whole legend. The stand-in has the same glyph, in the literal colour
    ``colour`` (:func:`set_stand_in_colour`), over ``source`` (:func:`stand_in_source`),
    shared by all stand-ins of the figure and never changed, so the legend is rebuilt only
    when its items change; sharing it keeps each stand-in to four Bokeh models (renderer,
    glyph, view and its filter) instead of eight. The view cannot be shared: BokehJS writes
    the indices of each renderer's view on the view model, and a shared view so changed
    made the legends rebuild (tests/browser/test_browser.py). Clicking the legend hides the
    stand-in; :func:`link_legend_clicks` hides the real renderer with it.
    """
    glyph = real.glyph.clone()
    r = fig.add_glyph(source, glyph)
    if colour is not None:
        set_stand_in_colour(r, colour)
    return r


def set_stand_in_colour(stand_in, colour):
    """The stand-in's icon in ``colour`` (its line and, for patches, its fill)."""
    g = stand_in.glyph
    for prop in ("line_color", "fill_color"):
        if prop in g.properties() and getattr(g, prop) != colour:
            setattr(g, prop, colour)


def stand_in_colour(stand_in):
    return stand_in.glyph.line_color


def _glyph(fig, source, glyph, **kw):
    """``glyph`` over ``source`` on ``fig``: one renderer and one glyph (the figure's glyph
    methods add a nonselection glyph as well, which nothing here needs: nothing is
    selectable)."""
    return fig.add_glyph(source, glyph, **kw)


#: Browser-side: a click on a legend item toggles the real renderer of the clicked stand-in.
_TOGGLE_REAL = """
for (const r of cb_obj.item.renderers) {
  const k = stand_ins.indexOf(r);
  if (k >= 0) reals[k].visible = !reals[k].visible;
}
"""


def link_legend_clicks(legend, pairs):
    """Clicking ``legend`` on a stand-in also toggles its real renderer (``pairs``: stand-in,
    real). The callback hangs on the legend, not on the items, so that the items do not
    reach the plotted data (see legend_stand_in)."""
    stand_ins, reals = zip(*pairs)
    legend.js_on_event("legend_item_click",
                       CustomJS(args=dict(stand_ins=list(stand_ins), reals=list(reals)),
                                code=_TOGGLE_REAL))


class Figures(Steps):
    """The three figures of one session and their data sources (named, for the browser tests).

    A session takes :meth:`copied`: a copy of the figures made once per process (copies.py),
    the same models in a tenth of the time of making them."""

    @classmethod
    def copied(cls, shown=None):
        """New figures for a session: a copy of this process's (copies.copied). ``shown``:
        ``(view, t, x_axis)``, figures already showing ``view`` (an rpam.Exploration kept for
        the life of the process, such as the default settings' shared solve) with the time
        cursor at ``t`` [s], as :meth:`update` and :meth:`update_cursor` make them; the
        template of each such ``shown`` is made once."""
        if shown is None:
            return copies.copied(cls.__qualname__, cls)
        view, t, x_axis = shown

        def make():
            figures = cls()
            figures.update(view, x_axis)
            figures.update_cursor(view, t, x_axis)
            return figures

        return copies.copied((cls.__qualname__, id(view), float(t), x_axis), make, keep=view)

    def _made(self):
        self._signatures = {}
        # one selection policy for every source (nothing here selects; each source would
        # otherwise carry a model of its own)
        self._policy = UnionRenderers()
        tools = "pan,wheel_zoom,box_zoom,reset,save"
        # the axes are added by _axes, with one ticker, formatter, label policy and scale for
        # all six of them (see _axes)
        common = dict(tools=tools, sizing_mode="stretch_width", height=380,
                      output_backend="canvas", toolbar_location="above",
                      x_axis_type=None, y_axis_type=None)
        self._ticker, self._formatter = BasicTicker(), BasicTickFormatter()
        self._label_policy, self._scale = AllLabels(), LinearScale()
        # --- strain path ---
        self.strain = figure(title=strain_title("rpam"), match_aspect=True, **common)
        self._axes(self.strain, "E_α [-],  D_α [1/s]", "E_β [-],  D_β [1/s]")
        self.src_E = self._cds({"x": [], "y": []}, name="strain-E")
        self.src_D = self._cds({"x": [], "y": []}, name="strain-D")
        self.src_strain_now = self._cds({"x": [], "y": [], "color": [], "label": []},
                                               name="strain-cursor")
        rE = _glyph(self.strain, self.src_E, Line(x="x", y="y", line_width=2, line_color="#000000"))
        rD = _glyph(self.strain, self.src_D, Line(x="x", y="y", line_width=2, line_color="#b22222",
                                                  line_dash="dashed"))
        _glyph(self.strain, self.src_strain_now, Scatter(x="x", y="y", size=11, fill_color="color",
                                                         line_color="white"))
        self.strain.add_layout(Legend(items=[
            LegendItem(label="E_α–E_β (strain)", renderers=[rE]),
            LegendItem(label="D_α–D_β (strain rate)", renderers=[rD]),
        ], location="top_right"))

        yield
        # --- theta_T against theta_D ---
        # ranges the server sets, still while a slider moves (ranges.py; :meth:`_fit_ranges`)
        still = lambda: dict(x_range=Range1d(0, 1), y_range=Range1d(0, 1))  # noqa: E731
        self.theta = figure(title="θ_T against θ_D", name="fig-theta", css_classes=["rpam-plot-theta"],
                            **still(), **common)
        self._axes(self.theta, "θ_D [°]", "θ_T [°]")
        # --- i against t or theta_D ---
        self.dev = figure(title="Deviation i = θ_D − θ_T", css_classes=["rpam-plot-i"], **still(), **common)
        self._axes(self.dev, X_AXES["t"], "i [°]")
        self.src_bounds = self._cds(_empty_lines(), name="i-bounds")
        # where a model has no real solution: shaded strips, named in the legend
        self.src_none_theta = self._cds({"x0": [], "x1": []}, name="theta-no-solution")
        self.src_none_i = self._cds({"x0": [], "x1": []}, name="i-no-solution")
        strip = dict(x0="x0", x1="x1", fill_color="#d62728", fill_alpha=0.08, line_alpha=0)
        self.r_none_theta = _glyph(self.theta, self.src_none_theta, VStrip(**strip))
        self.r_none_i = _glyph(self.dev, self.src_none_i, VStrip(**strip))
        rb = _glyph(self.dev, self.src_bounds, MultiLine(xs="xs", ys="ys", line_color="color",
                                                         line_dash="dashed", line_width=1.2))
        self.src_theta = {}
        self.src_i = {}
        self.r_theta = {}
        self.r_i = {}
        for m in MODEL_ORDER:
            self.src_theta[m] = self._cds(_empty_lines(), name=f"theta-{m}")
            self.src_i[m] = self._cds(_empty_lines(), name=f"i-{m}")
            if m == "free-rotating":
                # the band's edge opaque: its colour's 3:1 on white (at alpha 0.5 it had 1.7:1)
                make = lambda: Patches(xs="xs", ys="ys", fill_color="color", fill_alpha=0.18,  # noqa: E731
                                       line_color="color", line_width=1.5, line_dash=DASHES[m])
            else:
                make = lambda: MultiLine(xs="xs", ys="ys", line_color="color", line_width=2,  # noqa: E731
                                         line_dash=DASHES[m])
            self.r_theta[m] = _glyph(self.theta, self.src_theta[m], make(), name=f"curve-theta-{m}")
            self.r_i[m] = _glyph(self.dev, self.src_i[m], make(), name=f"curve-i-{m}")
        yield
        for fig in (self.strain, self.theta, self.dev):
            fig.x_range.syncable = fig.y_range.syncable = False
            fig.toolbar.logo = None  # no link off this server (the explorer runs offline)
        for fig, rends in ((self.theta, self.r_theta), (self.dev, self.r_i)):
            fig.add_tools(HoverTool(renderers=list(rends.values()), tooltips=[("", "@label")]))
        # icons 30 px long (Bokeh's 20 px showed one cycle of the longer dash patterns)
        self.theta_legend = Legend(items=[], click_policy="hide", ncols=2, margin=4, padding=4,
                                   label_text_font_size="11px", border_line_alpha=0, glyph_width=30)
        self.i_legend = Legend(items=[LegendItem(label="±φ/2 (free-rotating bounds)", renderers=[rb])],
                               click_policy="hide", ncols=2, margin=4, padding=4,
                               label_text_font_size="11px", border_line_alpha=0, glyph_width=30)
        # each legend in a figure of its own under its plot (key_figure), with its stand-ins
        self.theta_key, self.i_key = keys = key_figure("key-theta"), key_figure("key-i")
        keys[1].x_range, keys[1].y_range = keys[0].x_range, keys[0].y_range  # nothing to show
        for key in keys:
            key.x_scale = key.y_scale = self._scale
        self.theta_key.add_layout(self.theta_legend, "below")
        self.i_key.add_layout(self.i_legend, "below")
        self._rb = rb
        # legend stand-ins (see legend_stand_in): one per plotted renderer, made once
        st = {fig: stand_in_source(selection_policy=self._policy) for fig in keys}
        tk, ik = keys
        self.legend_theta = {m: legend_stand_in(tk, self.r_theta[m], st[tk], COLOURS[m]) for m in MODEL_ORDER}
        self.legend_i = {m: legend_stand_in(ik, self.r_i[m], st[ik], COLOURS[m]) for m in MODEL_ORDER}
        self.legend_none_theta = legend_stand_in(tk, self.r_none_theta, st[tk])
        self.legend_none_i = legend_stand_in(ik, self.r_none_i, st[ik])
        self.legend_bounds = legend_stand_in(ik, rb, st[ik], "#888888")
        self.i_legend.items[0].renderers = [self.legend_bounds]
        link_legend_clicks(self.theta_legend, [(self.legend_theta[m], self.r_theta[m]) for m in MODEL_ORDER]
                           + [(self.legend_none_theta, self.r_none_theta)])
        link_legend_clicks(self.i_legend, [(self.legend_i[m], self.r_i[m]) for m in MODEL_ORDER]
                           + [(self.legend_none_i, self.r_none_i), (self.legend_bounds, rb)])
        # --- the time cursor ---
        self.src_theta_now = self._cds({"x": [], "y": [], "color": []}, name="theta-cursor")
        self.src_i_now = self._cds({"x": [], "y": [], "color": []}, name="i-cursor")
        for fig, src in ((self.theta, self.src_theta_now), (self.dev, self.src_i_now)):
            _glyph(fig, src, Scatter(x="x", y="y", size=10, fill_color="color", line_color="white"))
        self.span_theta = Span(location=0, dimension="height", line_color="#999999", line_dash="dotted")
        self.span_i = Span(location=0, dimension="height", line_color="#999999", line_dash="dotted")
        self.theta.add_layout(self.span_theta)
        self.dev.add_layout(self.span_i)
        self._share_filter()
        # --- "no real solution" and other notes, drawn on the plots themselves ---
        self.note_theta = Title(text="", text_font_size="11px", text_color="#8b0000",
                                text_font_style="normal")
        self.note_i = Title(text="", text_font_size="11px", text_color="#8b0000",
                            text_font_style="normal")
        self.theta.add_layout(self.note_theta, "above")
        self.dev.add_layout(self.note_i, "above")
        # the measured points (the data tab): no Bokeh model until data is first shown
        self.src_theta_data = self.src_i_data = None
        self._measured = None

    def _axes(self, fig, x_label, y_label):
        """A linear x axis below and y axis left of ``fig``, with their grid lines, as
        ``figure()`` makes them, but all six axes of the session share one ticker, one tick
        formatter, one label policy and one scale: none of them holds state of its own
        (BokehJS computes ticks and labels per call and clones the scale for each frame), and
        each would otherwise be a model of its own, made, walked and sent per session
        (20 fewer of ~340)."""
        fig.x_scale = fig.y_scale = self._scale
        for dim, place, label in ((0, "below", x_label), (1, "left", y_label)):
            axis = LinearAxis(axis_label=label, ticker=self._ticker, formatter=self._formatter,
                              major_label_policy=self._label_policy)
            fig.add_layout(Grid(dimension=dim, axis=axis), "center")
            fig.add_layout(axis, place)

    def _share_filter(self):
        """One "all indices" filter for every renderer's view (each view is its own, see
        legend_stand_in; the filter holds no state, and each view would otherwise make one
        of its own: 31 Bokeh models of a session's ~370)."""
        self._all_indices = shared = AllIndices()
        for fig in (self.strain, self.theta, self.dev, self.theta_key, self.i_key):
            for r in fig.renderers:
                r.view.filter = shared  # set before it is read: no default filter is made

    def _cds(self, data, **kw):
        return ColumnDataSource(data, selection_policy=self._policy, **kw)

    # --- updates in place -------------------------------------------------------------------
    def update(self, view, x_axis="t"):
        """New data for every source from one exploration (the figures are kept). Sources
        whose content cannot have changed (the strain path when only the model's parameters
        moved, models not shown) are left alone, so that less goes over the websocket."""
        p = view.params
        fkey = flow_key(view)
        self._set(self.src_E, "E", fkey, lambda: strain_data(view)["E"])
        self._set(self.src_D, "D", fkey, lambda: strain_data(view)["D"])
        title = strain_title(p.get("flow", "rpam"))
        if self.strain.title.text != title:
            self.strain.title.text = title
        for m in MODEL_ORDER:
            shown = m in view.curves
            self._set(self.src_theta[m], ("theta", m), None if shown else "empty",
                      lambda m=m: theta_data(view, m))
            self._set(self.src_i[m], ("i", m), None if shown else ("empty",),
                      lambda m=m: i_data(view, m, x_axis))
        _replace(self.src_bounds, bounds_data(view, x_axis))
        self._set(self.src_none_theta, "none-theta", None, lambda: no_solution_data(view))
        self._set(self.src_none_i, "none-i", None, lambda: no_solution_data(view, x_axis))
        # the key of the "no real solution" shading stays while a model that can have no
        # solution is shown (not only while something is shaded), so that the legends keep
        # their size as phi crosses 30 deg and the page is not re-laid out
        has_none = any(not rpam.MODELS[m].always_real for m in view.curves)
        entries = []
        for m in MODEL_ORDER:
            if m in view.curves:
                label = rpam.MODELS[m].title
                if len(view.curves[m]) > 1:
                    vals = [r.params[view.family] for r in view.curves[m]]
                    label += f" ({SYMBOLS[view.family]} {min(vals):g}…{max(vals):g}, dark→light)"
                entries.append((m, label, shades(m, len(view.curves[m]))[0]))
        signature = (tuple(entries), has_none, self.src_theta_data is not None)
        if self._signatures.get("legend") != signature:  # new legend items only when they change
            none = "no real solution (shaded)"
            for m, _, colour in entries:  # the icon shows the first curve's colour
                for stand_in in (self.legend_theta[m], self.legend_i[m]):
                    set_stand_in_colour(stand_in, colour)
            self.theta_legend.items = [LegendItem(label=lb, renderers=[self.legend_theta[m]])
                                       for m, lb, _ in entries] \
                + ([LegendItem(label=none, renderers=[self.legend_none_theta])] if has_none else []) \
                + self._measured_items("theta")
            self.i_legend.items = [LegendItem(label="±φ/2 (free-rotating bounds)",
                                              renderers=[self.legend_bounds])] \
                + [LegendItem(label=lb, renderers=[self.legend_i[m]]) for m, lb, _ in entries] \
                + ([LegendItem(label=none, renderers=[self.legend_none_i])] if has_none else []) \
                + self._measured_items("i")
            self._signatures["legend"] = signature
        _assign(self.dev.xaxis[0], "axis_label", X_AXES[x_axis])
        self._measured_x(x_axis)
        # an empty note keeps its line (a no-break space), so that a note coming or going
        # (phi crossing 30 deg with the Cosserat-type model shown) does not re-lay out the page
        note = "\n".join(_short_note(n) for n in view.notes) or NO_NOTE
        _assign(self.note_theta, "text", note)
        _assign(self.note_i, "text", note)
        # a new meaning of the i plot's x: its old zoom means nothing there
        self._fit_ranges(new_x=self._signatures.get("x_axis", x_axis) != x_axis)
        self._signatures["x_axis"] = x_axis

    def with_key(self, name):
        """The θ_T–θ_D (``"theta"``) or i (``"dev"``) plot with its legend's figure under it
        (key_figure), one Bokeh column."""
        fig, key = (self.theta, self.theta_key) if name == "theta" else (self.dev, self.i_key)
        return Column(children=[fig, key], sizing_mode="stretch_width", spacing=0)

    def watch_zoom(self):
        """Follow the user's pan and zoom of the θ_T–θ_D and i plots (ranges.ZoomWatch: new
        ranges then change only what reset goes back to). Per session, after copying: a
        template holds no Python callback."""
        self._zoom = {fig: ZoomWatch(fig) for fig in (self.theta, self.dev)}

    def _drawn_by(self, fig):
        """The column data sources ``fig`` draws whose extent its ranges hold."""
        if fig is self.theta:
            return [*self.src_theta.values(), self.src_theta_data]
        return [*self.src_i.values(), self.src_bounds, self.src_i_data]

    def _fit_ranges(self, new_x=False):
        """The θ_T–θ_D and i plots' ranges: what they draw, padded and rounded (ranges.py),
        kept while the data still fills them; the i plot's x anew when ``new_x``."""
        zoom = getattr(self, "_zoom", {})
        for fig in (self.theta, self.dev):
            sources = [s for s in self._drawn_by(fig) if s is not None]
            for rng, keys in ((fig.x_range, ("xs", "x")), (fig.y_range, ("ys", "y"))):
                arrays = []
                for src in sources:
                    lines, points = (src.data.get(k) for k in keys)
                    arrays.extend(lines if lines is not None else ())  # a multi-line's list
                    if points is not None:
                        arrays.append(points)
                ext = extent(arrays)
                if ext is None:
                    continue
                fresh = new_x and fig is self.dev and rng is fig.x_range
                bounds = sticky_range(*ext, None if fresh else (rng.reset_start, rng.reset_end))
                watch = zoom.get(fig)
                if fresh and watch is not None:
                    watch.zoomed = False
                set_range(rng, bounds, zoomed=watch is not None and watch.zoomed and not fresh)

    def _set(self, src, key, signature, make):
        """Replace ``src.data`` unless its content is known to be what ``signature`` names.

        ``signature=None``: always replace. Empty strip sources are also left alone when
        they stay empty."""
        if signature is not None and self._signatures.get(key) == signature:
            return
        data = make()
        if signature is None and key in ("none-theta", "none-i"):
            if not data["x0"] and not src.data.get("x0"):
                return
        _replace(src, data)
        self._signatures[key] = signature

    # --- measured points (the data tab), added to the figures when first shown ---------------
    def show_measured(self, measured, x_axis="t", label=None):
        """Draw ``measured`` (an :class:`rpam.Measured`) on the θ_T–θ_D and i plots: θ_T
        against θ_D, and i against t or θ_D as ``x_axis`` says (every array is the
        Measured's own: its theta_D comes from rpam). The two sources ("theta-data",
        "i-data") and their glyphs are added to the figures the first time, so that a
        session that never loads data has none of their Bokeh models."""
        if self.src_theta_data is None:
            self._add_measured()
        self._measured = measured
        _replace(self.src_theta_data, {"x": measured.theta_D, "y": measured.theta_T})
        self._measured_x(x_axis, force=True)
        self._fit_ranges()
        text = label or f"measured: {measured.source} ({measured.n} points)"
        for item in self._data_items.values():
            if getattr(item.label, "value", None) != text:
                item.label = value(text)  # a text, not a column's name

    def _add_measured(self):
        self.src_theta_data = self._cds({"x": [], "y": []}, name="theta-data")
        self.src_i_data = self._cds({"x": [], "y": []}, name="i-data")
        self._data_items = {}
        for key, fig, src, legend in (("theta", self.theta, self.src_theta_data, self.theta_legend),
                                      ("i", self.dev, self.src_i_data, self.i_legend)):
            r = _glyph(fig, src, Scatter(x="x", y="y", size=4, marker="circle", fill_color="#555555",
                                         fill_alpha=0.55, line_color=None), name=f"points-{key}-data")
            r.view.filter = self._all_indices
            # the item shows the real renderer: its legend is rebuilt when the points change
            # (an upload, a change of the i plot's x), never when a slider moves
            item = LegendItem(label=value("measured"), renderers=[r])
            self._data_items[key] = item
            legend.items = [*legend.items, item]
        self._signatures.pop("legend", None)  # the next update lists the item with the models

    def _measured_items(self, key):
        return [] if self.src_theta_data is None else [self._data_items[key]]

    def _measured_x(self, x_axis, force=False):
        """The i plot's points against t or θ_D (the explorer's x-axis choice)."""
        m = self._measured
        if m is None or (not force and self._signatures.get("i-data") == x_axis):
            return
        _replace(self.src_i_data, {"x": m.t if x_axis == "t" else m.theta_D, "y": m.i})
        self._signatures["i-data"] = x_axis

    def present(self, on):
        """Larger type and plots sized for a 1280×720 projector (``on``), or the default;
        ``on="phone"``: type as large, the legends in one column, plots as high as a phone held
        sideways (390 px)."""
        size = PHONE if on == "phone" else PRESENT if on else NORMAL
        for fig in (self.strain, self.theta, self.dev):
            _assign(fig, "height", size["height"])
            _assign(fig.title, "text_font_size", size["title"])
            for axis in (*fig.xaxis, *fig.yaxis):
                _assign(axis, "axis_label_text_font_size", size["label"])
                _assign(axis, "major_label_text_font_size", size["ticks"])
        for legend in (self.theta_legend, self.i_legend):
            _assign(legend, "label_text_font_size", size["legend"])
            _assign(legend, "ncols", size.get("ncols", 2))  # a phone: one column, as wide as the plot

    def touch(self, on):
        """No drag tool active (``on``: a finger's drag over a plot scrolls the page; the
        toolbar's pan or box zoom turns one on), or Bokeh's default (pan)."""
        for fig in (self.strain, self.theta, self.dev):
            _assign(fig.toolbar, "active_drag", None if on else "auto")

    def update_cursor(self, view, t, x_axis="t"):
        strain, th, ii, td, x_now, _ = cursor_data(view, t, x_axis)
        _replace(self.src_strain_now, strain)
        _replace(self.src_theta_now, th)
        _replace(self.src_i_now, ii)
        _assign(self.span_theta, "location", td)
        _assign(self.span_i, "location", x_now)

    def release(self):
        for src in self.sources():
            src.data = {k: [] for k in src.data}
        self._signatures.clear()
        self._measured = None

    def sources(self):
        data = [s for s in (self.src_theta_data, self.src_i_data) if s is not None]
        return [self.src_E, self.src_D, self.src_strain_now, self.src_bounds, self.src_none_theta,
                self.src_none_i, self.src_theta_now,
                self.src_i_now, *self.src_theta.values(), *self.src_i.values(), *data]


def _same(a, b):
    if a is b:  # e.g. the theta_D samples the solver shares between views
        return True
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.shape(a) == np.shape(b) and np.array_equal(a, b, equal_nan=True)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    try:
        return bool(a == b) or (a != a and b != b)
    except (TypeError, ValueError):
        return False


def _replace(src, data):
    """New column data for ``src``, sending only the columns that changed.

    When the columns and their lengths stay, only changed columns are updated (a Bokeh
    ColumnDataChanged event with just those columns: e.g. the y arrays when only phi moved,
    the x arrays being the same theta_D); otherwise the whole dict is replaced."""
    old = src.data
    if set(old) == set(data) and all(len(old[k]) == len(data[k]) for k in data) and all(
        not isinstance(v, list) or all(np.shape(x) == np.shape(y) for x, y in zip(old[k], v))
        for k, v in data.items()
    ):
        changed = {k: v for k, v in data.items() if not _same(old[k], v)}
        if changed:
            src.data.update(changed)
        return
    src.data = data


def _assign(model, attr, value):
    """Set a Bokeh property only when it changes (each change is a websocket message)."""
    if getattr(model, attr) != value:
        setattr(model, attr, value)


def _short_note(note):
    """A note short enough for one line over a plot a third of a 1280 px screen wide (a
    longer one widened the figure and the page); the whole note is above the plots."""
    title, _, msg = note.partition(": ")
    if "no real solution" in msg:
        return f"{title}: no real solution where shaded"
    if msg.startswith("Euler beyond its stability limit"):
        return f"{title}: Euler step beyond its stability limit"
    return note
