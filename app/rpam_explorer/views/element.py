"""The element view: the soil sample itself at the time cursor — the unit square carried by
F(t) with the velocity field around it, the strain-rate cross at θ_D, each model's stress
cross at θ_T (the free-rotating model as the wedge θ_D ± φ/2), the slip lines of one model,
and the Mohr circles of stress and of strain rate with their poles. Built when its tab is
first shown.

Every number comes from :func:`rpam.element_frames` (and rpam's face and segment
functions), computed once per solve for all the frames of the time cursor and sent to the
browser in one flat array. Moving this view's cursor or pressing play only *indexes* that
array in the browser (``_SHOW_FRAME``: it picks frame k and hands the slices to the glyphs;
no formula of the paper is in it), so it runs at frame rate with no server round trip: the
slider, the play button and the sources it writes are not synced back to the server.
"""

from __future__ import annotations

import numpy as np
import panel as pn
import param
from bokeh.layouts import row as bk_row
from bokeh.models import (Arc, Arrow, ColumnDataSource, CustomJS, Patch, Scatter, Segment, Slider,
                          Title, Toggle, VeeHead, Wedge)
from bokeh.models import Circle as CircleGlyph
from bokeh.plotting import figure

import rpam

from ..patches import panes
from ..patches.workarounds import one_message
from ..state import CURSOR_STEPS
from .gif import GifMaker
from .plots import COLOURS, DASHES, MODEL_ORDER

#: Models with a stress cross (the free-rotating band is drawn as its wedge).
CROSS_MODELS = tuple(m for m in MODEL_ORDER if m != "free-rotating")
#: Half-size of the element figure [-].
EXTENT = 1.9
#: The element's square [px], and in the phone layout (a phone is at least 360 px wide, and
#: one held sideways is 390 px high)
SQUARE, PHONE_SQUARE = 470, 350
#: Frames per second of play (one frame of the time cursor each tick).
PLAY_FPS = 40

INTRO = ("## The element\nThe unit square of sand carried by the designed flow (eq 8: arrows "
         "show v = L x), its principal strain-rate axes at θ_D (black cross) and each model's "
         "principal stress axes at θ_T (its colour; the free-rotating model: the purple wedge "
         "θ_D ± φ/2 of admissible axes). The paper's θ_T is the least compressive axis (its "
         "major stress, tension positive); the dashed lines are the picked model's slip "
         "lines S₁, S₂ at θ_T ∓ (45° + φ/2). Right: the Mohr circles of stress (compression "
         "positive, over the mean stress p, with the Coulomb lines τ = ±σ tan φ) and of strain "
         "rate (extension positive), each with its pole; the chords from the pole run parallel "
         "to the faces they reach. The cursor and ▶ here run in the browser alone.")

#: Browser-side: show frame k (the slider's value) — pick slices of the flat frame array
#: and give them to the glyph sources; set the caption. Indexing only.
_SHOW_FRAME = """
const n = frames.data.v.length / width;
const k = Math.max(0, Math.min(Math.round(slider.value), n - 1));
const v = frames.data.v, base = k * width;
for (const [src, cols] of targets) {
  const d = Object.assign({}, src.data);
  for (const [name, off, w] of cols) d[name] = v.slice(base + off, base + off + w);
  src.data = d;
}
const info = texts.data.info;
if (info.length > k) caption.text = info[k];
"""

#: Browser-side play: while the button is down, each animation frame shows the cursor frame
#: that ``fps`` frames per second have reached since play began (frames are skipped, never
#: queued, if the page paints more slowly), looping over the cursor's range.
_PLAY = """
const me = toggle;
if (!me.active) { me._rpam_playing = false; return; }
if (me._rpam_playing) return;
me._rpam_playing = true;
const k0 = slider.value, t0 = performance.now(), n = slider.end + 1;
const tick = (now) => {
  if (!me.active || !me._rpam_playing) return;
  const k = (k0 + Math.floor((now - t0) * fps / 1000)) % n;
  if (k !== slider.value) slider.value = k;
  requestAnimationFrame(tick);
};
requestAnimationFrame(tick);
"""


def _src(data, name):
    src = ColumnDataSource(data, name=name)
    src.syncable = False  # written in the browser by _SHOW_FRAME: not sent back
    return src


class ElementFigures:
    """The three Bokeh figures of the element view and their sources."""

    def __init__(self):
        tools = "pan,wheel_zoom,reset,save"
        self.element = figure(title="The element at t", match_aspect=True, tools=tools,
                              x_range=(-EXTENT, EXTENT), y_range=(-EXTENT, EXTENT),
                              x_axis_label="X₁ [-]", y_axis_label="X₂ [-]", width=SQUARE, height=SQUARE,
                              name="fig-element", css_classes=["rpam-element"])
        self.stress = figure(title="Mohr circle of stress (compression +)", match_aspect=True,
                             tools=tools, x_axis_label="σ/p [-]", y_axis_label="τ/p [-]",
                             width=340, height=300, name="fig-mohr-stress")
        self.rate = figure(title="Mohr circle of strain rate (extension +)", match_aspect=True,
                           tools=tools, x_axis_label="D_n [1/s]", y_axis_label="D_s [1/s]",
                           width=340, height=300, name="fig-mohr-rate")
        for f in (self.element, self.stress, self.rate):
            f.toolbar.logo = None
            f.x_range.syncable = f.y_range.syncable = False
        self.caption = Title(text="", text_font_size="12px", text_font_style="normal")
        self.caption.syncable = False
        self.element.add_layout(self.caption, "above")
        e = self.element
        # the element
        self.src_square = _src({"x": [], "y": []}, "element-square")
        e.add_glyph(self.src_square, Patch(x="x", y="y", fill_color="#d9c48f", fill_alpha=0.6,
                                           line_color="#8a6d1f", line_width=2))
        self.src_arrows = _src({"x0": [], "y0": [], "x1": [], "y1": []}, "element-arrows")
        e.add_layout(Arrow(source=self.src_arrows, x_start="x0", y_start="y0", x_end="x1", y_end="y1",
                           line_color="#9a9a9a", line_width=1,
                           end=VeeHead(size=6, fill_color="#9a9a9a", line_color="#9a9a9a")))
        self.src_wedge = _src({"start": [], "end": [], "x": [], "y": []}, "element-wedge")
        e.add_glyph(self.src_wedge, Wedge(x="x", y="y", radius=1.35, start_angle="start", end_angle="end",
                                          start_angle_units="deg", end_angle_units="deg",
                                          fill_color=COLOURS["free-rotating"], fill_alpha=0.18,
                                          line_alpha=0))
        self.src_slip = _src({"x0": [], "y0": [], "x1": [], "y1": []}, "element-slip")
        e.add_glyph(self.src_slip, Segment(x0="x0", y0="y0", x1="x1", y1="y1", line_color="#444444",
                                           line_dash="dashed", line_width=1.5))
        self.src_cross = _src({"x0": [], "y0": [], "x1": [], "y1": [], "color": [], "width": [], "dash": []},
                              "element-crosses")
        e.add_glyph(self.src_cross, Segment(x0="x0", y0="y0", x1="x1", y1="y1", line_color="color",
                                            line_width="width", line_dash="dash"))
        self.src_arc = _src({"start": [], "end": [], "x": [], "y": []}, "element-i-arc")
        e.add_glyph(self.src_arc, Arc(x="x", y="y", radius=0.95, start_angle="start", end_angle="end",
                                      start_angle_units="deg", end_angle_units="deg",
                                      line_color="#b22222", line_width=2.5))
        # the stress circle: static circle and Coulomb lines (per solve), moving poles
        s = self.stress
        self.src_s_circle = ColumnDataSource({"x": [], "y": [], "r": []}, name="mohr-stress-circle")
        s.add_glyph(self.src_s_circle, CircleGlyph(x="x", y="y", radius="r", fill_alpha=0,
                                                   line_color="#555555", line_width=1.5))
        self.src_coulomb = ColumnDataSource({"x0": [], "y0": [], "x1": [], "y1": []}, name="mohr-coulomb")
        s.add_glyph(self.src_coulomb, Segment(x0="x0", y0="y0", x1="x1", y1="y1", line_color="#8b0000",
                                              line_dash="dotted", line_width=1.2))
        self.src_s_chords = _src({"x0": [], "y0": [], "x1": [], "y1": []}, "mohr-stress-chords")
        s.add_glyph(self.src_s_chords, Segment(x0="x0", y0="y0", x1="x1", y1="y1", line_color="#444444",
                                               line_dash="dashed", line_width=1.2))
        self.src_s_points = _src({"x": [], "y": [], "color": [], "marker": []}, "mohr-stress-points")
        s.add_glyph(self.src_s_points, Scatter(x="x", y="y", size=9, fill_color="color",
                                               line_color="white", marker="marker"))
        # the strain-rate circle
        r = self.rate
        self.src_r_circle = _src({"x": [], "y": [], "r": []}, "mohr-rate-circle")
        r.add_glyph(self.src_r_circle, CircleGlyph(x="x", y="y", radius="r", fill_alpha=0,
                                                   line_color="#555555", line_width=1.5))
        self.src_r_chords = _src({"x0": [], "y0": [], "x1": [], "y1": []}, "mohr-rate-chords")
        r.add_glyph(self.src_r_chords, Segment(x0="x0", y0="y0", x1="x1", y1="y1", line_color="#444444",
                                               line_dash="dashed", line_width=1.2))
        self.src_r_points = _src({"x": [], "y": [], "color": [], "marker": []}, "mohr-rate-points")
        r.add_glyph(self.src_r_points, Scatter(x="x", y="y", size=9, fill_color="color",
                                               line_color="white", marker="marker"))
        # the frames and the browser-side cursor
        self.frames = ColumnDataSource({"v": np.zeros(0)}, name="element-frames")
        self.texts = ColumnDataSource({"info": []}, name="element-texts")
        self.slider = Slider(start=0, end=CURSOR_STEPS, value=0, step=1, width=330,
                             title="Time cursor of the element (frame)", name="element-cursor")
        self.slider.syncable = False
        self.play = Toggle(label="▶ Play / ❚❚", width=110, name="element-play")
        self.play.syncable = False
        self.show_frame = CustomJS(args=dict(frames=self.frames, texts=self.texts, slider=self.slider,
                                             caption=self.caption, targets=[], width=1),
                                   code=_SHOW_FRAME)
        self.slider.js_on_change("value", self.show_frame)
        self.frames.js_on_change("data", self.show_frame)
        self.play.js_on_change("active", CustomJS(args=dict(toggle=self.play, slider=self.slider,
                                                            fps=PLAY_FPS), code=_PLAY))

    def layout(self):
        return bk_row(self.slider, self.play)

    def targets(self):
        """The sources the browser writes per frame, and the packed columns of each."""
        return {
            self.src_square: ("x", "y"),
            self.src_arrows: ("x0", "y0", "x1", "y1"),
            self.src_wedge: ("start", "end"),
            self.src_slip: ("x0", "y0", "x1", "y1"),
            self.src_cross: ("x0", "y0", "x1", "y1"),
            self.src_arc: ("start", "end"),
            self.src_s_chords: ("x0", "y0", "x1", "y1"),
            self.src_s_points: ("x", "y"),
            self.src_r_circle: ("x", "y", "r"),
            self.src_r_chords: ("x0", "y0", "x1", "y1"),
            self.src_r_points: ("x", "y"),
        }


def frame_columns(fr, pick):
    """Every moving column of the element view, per frame: {(source key, column): (n, w)
    array}, and the static columns {source key: {column: list}} that go with them. All
    numbers from rpam (the frames, rpam.face_point, rpam's axis segments); here they are
    only arranged."""
    n = len(fr)
    cols, static = {}, {}

    def put(key, **arrays):
        for name, a in arrays.items():
            cols[(key, name)] = np.asarray(a, dtype=float).reshape(n, -1)

    put("square", x=fr.square_x, y=fr.square_y)
    put("arrows", x0=fr.arrows[:, 0], y0=fr.arrows[:, 1], x1=fr.arrows[:, 2], y1=fr.arrows[:, 3])
    if fr.wedge is not None:
        lo, hi = fr.wedge[:, 0], fr.wedge[:, 1]
        put("wedge", start=np.stack([lo, lo + 180.0], 1), end=np.stack([hi, hi + 180.0], 1))
        static["wedge"] = {"x": [0.0, 0.0], "y": [0.0, 0.0]}
    else:
        put("wedge", start=np.zeros((n, 0)), end=np.zeros((n, 0)))
        static["wedge"] = {"x": [], "y": []}
    # crosses: the strain-rate axes (black), then each model's stress axes
    # (each model's axes in its colour and its dash pattern, plots.DASHES)
    angles, colours, widths = [fr.theta_D, fr.theta_D + 90.0], ["#000000"] * 2, [3.0, 3.0]
    dashes = [[], []]
    for m in CROSS_MODELS:
        if m in fr.theta_T:
            th = fr.theta_T[m]
            angles += [th, th + 90.0]
            colours += [COLOURS[m]] * 2
            widths += [2.0, 2.0]
            dashes += [DASHES[m]] * 2
    x0, y0, x1, y1 = rpam.axis_segments(np.stack(angles, 1), 2.6)
    put("cross", x0=x0, y0=y0, x1=x1, y1=y1)
    static["cross"] = {"color": colours, "width": widths, "dash": dashes}
    if pick in fr.theta_T:
        S1, S2 = fr.slip[pick]
        x0, y0, x1, y1 = rpam.axis_segments(np.stack([S1, S2], 1), 3.4)
        put("slip", x0=x0, y0=y0, x1=x1, y1=y1)
        th, td = fr.theta_T[pick], fr.theta_D
        put("arc", start=np.minimum(th, td), end=np.maximum(th, td))
        static["arc"] = {"x": [0.0], "y": [0.0]}
    else:
        for key, names in (("slip", ("x0", "y0", "x1", "y1")), ("arc", ("start", "end"))):
            put(key, **{c: np.zeros((n, 0)) for c in names})
        static["arc"] = {"x": [], "y": []}
    # the stress circles: each model's pole; the picked model's X-face and chords from its
    # pole to its X-face and to the Coulomb points (the faces of S1 and S2)
    px, py, pc, pm = [], [], [], []
    for m in CROSS_MODELS:
        if m in fr.stress:
            c = fr.stress[m]
            px.append(c.pole_normal)
            py.append(c.pole_shear)
            pc.append(COLOURS[m])
            pm.append("circle")
    chords = [np.zeros((n, 0))] * 4
    rate = fr.rate
    rpx, rpy = [rate.pole_normal, rate.x_normal], [rate.pole_shear, rate.x_shear]
    rc, rm = ["#b22222", "#b22222"], ["circle", "square"]
    r_chords = [np.zeros((n, 0))] * 4
    if pick in fr.stress:
        c = fr.stress[pick]
        (n1, t1), (n2, t2) = rpam.coulomb_points(fr.phi)
        px += [c.x_normal]
        py += [c.x_shear]
        pc += [COLOURS[pick]]
        pm += ["square"]
        ends_n = np.stack([c.x_normal, np.full(n, n1), np.full(n, n2)], 1)
        ends_t = np.stack([c.x_shear, np.full(n, t1), np.full(n, t2)], 1)
        pole_n = np.repeat(c.pole_normal[:, None], 3, 1)
        pole_t = np.repeat(c.pole_shear[:, None], 3, 1)
        chords = [pole_n, pole_t, ends_n, ends_t]
        # the same faces (the X-face, S1, S2) on the strain-rate circle
        S1, S2 = fr.slip[pick]
        f1 = rpam.face_point(*fr.D, S1)
        f2 = rpam.face_point(*fr.D, S2)
        rpx += [f1[0], f2[0]]
        rpy += [f1[1], f2[1]]
        rc += [COLOURS[pick]] * 2
        rm += ["triangle", "inverted_triangle"]
        r_ends_n = np.stack([rate.x_normal, f1[0], f2[0]], 1)
        r_ends_t = np.stack([rate.x_shear, f1[1], f2[1]], 1)
        r_chords = [np.repeat(rate.pole_normal[:, None], 3, 1), np.repeat(rate.pole_shear[:, None], 3, 1),
                    r_ends_n, r_ends_t]
    put("s_points", x=np.stack(px, 1) if px else np.zeros((n, 0)), y=np.stack(py, 1) if py else np.zeros((n, 0)))
    static["s_points"] = {"color": pc, "marker": pm}
    put("s_chords", x0=chords[0], y0=chords[1], x1=chords[2], y1=chords[3])
    put("r_circle", x=rate.centre, y=np.zeros(n), r=rate.radius)
    put("r_points", x=np.stack(rpx, 1), y=np.stack(rpy, 1))
    static["r_points"] = {"color": rc, "marker": rm}
    put("r_chords", x0=r_chords[0], y0=r_chords[1], x1=r_chords[2], y1=r_chords[3])
    return cols, static


def _key_icon(colour, dash, width=2):
    """The key's icon of a model: a short line in its colour and dash pattern as the element
    draws its axes (``dash`` None: a square, the free-rotating wedge), hidden from screen
    readers (the title beside it names the model)."""
    if dash is None:
        return f'<span style="color:{colour}" aria-hidden="true">■</span>'
    pattern = f' stroke-dasharray="{" ".join(map(str, dash))}"' if dash else ""
    return (f'<svg width="30" height="10" aria-hidden="true" style="vertical-align:middle">'
            f'<line x1="0" y1="5" x2="30" y2="5" stroke="{colour}" stroke-width="{width}"{pattern}/></svg>')


def frame_texts(fr, pick):
    """The caption of each frame: t, θ_D, and the picked model's θ_T and i (from rpam)."""
    out = []
    for k in range(len(fr)):
        text = f"t = {fr.t[k]:.2f} s   θ_D = {fr.theta_D[k]:.1f}°"
        if pick in fr.theta_T and np.isfinite(fr.theta_T[pick][k]):
            text += f"   θ_T = {fr.theta_T[pick][k]:.1f}°   i = {fr.i[pick][k]:.1f}°"
        elif pick in fr.theta_T:
            text += f"   {rpam.MODELS[pick].title}: no real solution at this t"
        out.append(text)
    return out


class ElementView(param.Parameterized):
    """The element tab of one session."""

    pick = param.Selector(default="double-shearing", objects=list(CROSS_MODELS),
                          label="Slip lines, Mohr poles and i of")

    def __init__(self, state, **params):
        super().__init__(**params)
        self.state = state
        self.figures = ElementFigures()
        self.pick_widget = pn.widgets.Select.from_param(
            self.param.pick, width=300, css_classes=["rpam-element-pick"])
        self.pick_widget.options = {rpam.MODELS[m].title: m for m in CROSS_MODELS}
        self.note = panes.HTML("", css_classes=["rpam-element-note"], margin=(0, 10))
        self.key = panes.HTML("", css_classes=["rpam-element-key"], margin=(0, 10))
        self._view = None
        self._frames = None
        self._layout = None
        self.gif = GifMaker()
        self.gif.button.on_click(lambda e: self.gif.start(self._view))
        one_message(self.gif.button)
        self.param.watch(lambda e: self.update(self._view), "pick")

    @classmethod
    def for_explorer(cls, explorer):
        """The view of ``explorer``'s session, showing its last solve at its cursor; the
        explorer's time cursor moves the element's too (in the browser: the element's own
        cursor and play button go nowhere else)."""
        view = cls(explorer.state)
        view.start_at(explorer.state.cursor)
        view.update(explorer.view, explorer.state.cursor)
        explorer.controls.widgets["cursor"].jslink(view.figures.slider, value="value")
        return view

    def start_at(self, cursor):
        """The element's cursor at the explorer's (once, when the view is built: later the
        browser alone moves it)."""
        self.figures.slider.value = int(np.clip(cursor, 0, CURSOR_STEPS))

    def frame_times(self, view):
        """The frame times [s]: the explorer's time cursor positions over [0, t_end]."""
        return np.linspace(0.0, float(view.params["t_end"]), CURSOR_STEPS + 1)

    def update(self, view, cursor=None):
        """New frames for ``view`` (an rpam.Exploration): computed by rpam, packed, sent once."""
        if view is None:
            return
        self._view = view
        results = {m: view.result(m) for m in view.models}
        if not results:
            self.note.object = "<p>Show at least one model in the explorer to draw its element.</p>"
            return
        fr = rpam.element_frames(results, self.frame_times(view), phi=view.params["phi"])
        self._frames = fr
        pick = self.pick
        shown = [m for m in CROSS_MODELS if m in fr.theta_T]
        if pick not in fr.theta_T and shown:
            pick = shown[0]
        cols, static = frame_columns(fr, pick)
        f = self.figures
        keys = {"square": f.src_square, "arrows": f.src_arrows, "wedge": f.src_wedge, "slip": f.src_slip,
                "cross": f.src_cross, "arc": f.src_arc, "s_chords": f.src_s_chords,
                "s_points": f.src_s_points, "r_circle": f.src_r_circle, "r_chords": f.src_r_chords,
                "r_points": f.src_r_points}
        blocks, spec, off = [], {}, 0
        for (key, name), a in cols.items():
            blocks.append(a)
            spec.setdefault(key, []).append([name, off, a.shape[1]])
            off += a.shape[1]
        width = max(off, 1)
        flat = np.ascontiguousarray(np.concatenate(blocks, axis=1)).ravel()
        k = int(self.figures.slider.value) if cursor is None else int(np.clip(cursor, 0, CURSOR_STEPS))
        # the first picture from the server (the browser redraws its own frame after)
        for key, src in keys.items():
            data = {name: flat[k * width + o: k * width + o + w].copy() for name, o, w in spec[key]}
            data.update(static.get(key, {}))
            src.data = data
        # the stress circle at yield and the Coulomb lines through the points where it
        # touches them (rpam.stress_state, rpam.coulomb_points), drawn out to past the circle
        st0 = rpam.stress_state(0.0, fr.phi)
        c0, r0 = float(st0.centre), float(st0.radius)
        f.src_s_circle.data = {"x": [c0], "y": [0.0], "r": [r0]}
        top = c0 + r0 + 0.2
        ends = [(n / np.hypot(n, t), t / np.hypot(n, t)) for n, t in rpam.coulomb_points(fr.phi)]
        reach = [top / max(u, 1e-6) for u, _ in ends]
        f.src_coulomb.data = {"x0": [0.0, 0.0], "y0": [0.0, 0.0],
                              "x1": [u * k for (u, _), k in zip(ends, reach)],
                              "y1": [v * k for (_, v), k in zip(ends, reach)]}
        f.texts.data = {"info": frame_texts(fr, pick)}
        f.show_frame.args = dict(f.show_frame.args, width=width,
                                 targets=[[keys[key], spec[key]] for key in keys])
        f.frames.data = {"v": flat}
        f.caption.text = f.texts.data["info"][k]
        # the colour and dash on the icon only: the text stays black (contrast >= 4.5:1 whatever the colour)
        key = " ".join(f'<span>{_key_icon(COLOURS[m], DASHES[m] if m != "free-rotating" else None)} '
                       f'{rpam.MODELS[m].title}</span>' for m in MODEL_ORDER if m in view.models)
        self.key.object = f"<p>{_key_icon('#000000', [], 3)} strain-rate axes θ_D (black) {key}</p>"
        missing = [rpam.MODELS[m].title for m in view.models if m not in fr.theta_T and m != "free-rotating"]
        self.note.object = ("" if not missing else
                            f"<p>Not drawn: {', '.join(missing)}.</p>")

    def panel(self):
        if self._layout is None:
            f = self.figures
            self._square = panes.Figure(f.element)
            self._layout = pn.Column(
                panes.Markdown(INTRO, margin=(0, 10)),
                pn.Row(self.pick_widget, panes.Figure(f.layout())),
                self.key, self.note, self.gif.panel(),
                pn.Row(self._square, pn.Column(panes.Figure(f.stress), panes.Figure(f.rate))),
                sizing_mode="stretch_width")
            self.arrange(self.state.layout)
            self.state.param.watch(lambda e: self.arrange(e.new), ["layout"])
        return self._layout

    def arrange(self, layout):
        """The element's square 470 px wide, or in the phone layout PHONE_SQUARE px: within a
        390 px phone's width (at 470 px it scrolled sideways) and whole on the screen of one
        held sideways (390 px high)."""
        size = PHONE_SQUARE if layout == "phone" else SQUARE
        fig = self.figures.element
        if fig.width != size:
            fig.width = fig.height = size

    def release(self):
        self.gif.release()
        self._view = None
        self._frames = None
        f = self.figures
        f.frames.data = {"v": np.zeros(0)}
