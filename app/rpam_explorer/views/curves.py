"""The explorer's curves view: the strain circle, θ_T against θ_D and i with the ±φ/2 band
(three Bokeh figures updated in place, plots.py), the time cursor, the readouts of the
averaged i, and the paper's presets.

It shows the last good :class:`rpam.Exploration` it was handed; every number comes from it
(or from :func:`rpam.state_at` for the cursor).
"""

from __future__ import annotations

import html

import panel as pn

import rpam

from ..compat_versions import label
from ..patches import panes
from ..patches.workarounds import one_message, served
from ..steps import Steps
from .controls import TOP_MESSAGES
from .plots import Figures, curve_label, family_text
from .tours import TourPanel
from .volume_plot import VolumeFigure, has_volume

#: Presets offered (the paper's figure set-ups of rpam.PRESETS), in the paper's order.
PRESET_NAMES = ("fig1", "fig2a", "fig2b", "fig3", "fig4a", "fig4b", "fig5")
#: Width of each preset's button [px].
PRESET_WIDTH = 58
#: Styles of a text for screen readers only (in the page, out of sight).
SR_ONLY = {"position": "absolute", "width": "1px", "height": "1px", "overflow": "hidden",
           "clip-path": "inset(50%)", "white-space": "nowrap"}
#: The one-column layouts (a phone's, a tablet's).
COMPACT = ("phone", "tablet")

#: Browser-side, run once the document is ready: where the page holds the strain path's slot
#: (:meth:`CurvesView._strain_or_slot`), its button is pressed once the page is scrolled to
#: within a screen of it or past it (the slot's view found among Bokeh's views).
STRAIN_LATER = r"""
const find = (v) => {
  if (!v) return null;
  if (v.model && (v.model.css_classes || []).includes('rpam-strain-slot')) return v;
  for (const c of (v.child_views || [])) { const f = find(c); if (f) return f; }
  return null;
};
let slot = null;
for (const r of (Bokeh.index.roots || Object.values(Bokeh.index))) { slot = find(r); if (slot) break; }
if (!slot) return;
// checked once a frame while the page scrolls or resizes (a jump by the End key or a link
// passes over the slot without a frame in which an IntersectionObserver would see it)
let queued = false, done = false;
const check = () => {
  queued = false;
  const gone = !slot.el.isConnected;  // the layout changed: the figure is in the page already
  if (done || (!gone && slot.el.getBoundingClientRect().top > 2 * window.innerHeight)) return;
  done = true;
  window.removeEventListener('scroll', later);
  window.removeEventListener('resize', later);
  const b = !gone && slot.child_views.length ? slot.child_views[0].el.shadowRoot.querySelector('button') : null;
  if (b) b.click();
};
const later = () => { if (!queued) { queued = true; requestAnimationFrame(check); } };
window.addEventListener('scroll', later, {passive: true});
window.addEventListener('resize', later, {passive: true});
later();
"""


def _assign_param(obj, name, value):
    """Set a Panel object's parameter only when it changes (each change is a message)."""
    if getattr(obj, name) != value:
        setattr(obj, name, value)


def _unrow(col, row, keep):
    """Move the objects of ``row`` after its first ``keep`` into ``col``, one under another
    after ``row`` (:func:`_rerow` puts them back)."""
    moved = row.objects[keep:]
    row.objects = row.objects[:keep]
    at = col.objects.index(row) + 1
    col.objects = col.objects[:at] + moved + col.objects[at:]
    row._rpam_moved = moved


def _rerow(col, row):
    moved = getattr(row, "_rpam_moved", None)
    if not moved:
        return
    col.objects = [o for o in col.objects if all(o is not m for m in moved)]
    row.objects = row.objects + moved
    row._rpam_moved = None


class PresetButtons(pn.widgets.RadioButtonGroup):
    """Panel's group of buttons with none pressed until one is: Panel's presses the first
    when made without a value, unless the class allows none (its ``_allows_none``, as
    Panel's AutocompleteInput does; tests/app/test_explorer.py checks that a fresh session's has
    none)."""

    _allows_none = True


def _fmt(v):
    return f"{v:.6g}"


def paragraph(text):
    """Plain text as one HTML paragraph (escaped)."""
    return f"<p>{html.escape(text)}</p>"


def preset_caption(p):
    """One line under the preset buttons: the figure, what it shows, and where it is checked."""
    sec = html.escape(str(p.get("section", "")))
    return (f"<p><strong>{html.escape(p['title'])}</strong> — {html.escape(p['caption'])}. "
            f"(Paper §{sec}; see <code>REPRODUCTION.md</code> §{sec}.)</p>")


#: Rows of the data table per curve (evenly spaced samples of what is plotted).
TABLE_ROWS = 41


def data_table(view, x_axis="t"):
    """An HTML table of what the θ_T–θ_D and i plots show: per curve, t, θ_D, θ_T and i at
    :data:`TABLE_ROWS` evenly spaced samples of rpam's result (the CSV has every sample);
    the band's curve gives its two edges."""
    import numpy as np

    parts = []
    for m in view.models:
        for k, r in enumerate(view.curves.get(m, ())):
            n = len(r.t)
            idx = np.unique(np.linspace(0, n - 1, min(TABLE_ROWS, n)).round().astype(int))
            title = html.escape(curve_label(view, m, r))
            if r.is_band:
                lo, hi = rpam.band_deviation(r)
                head = ("t [s]", "θ_D [°]", "θ_T lower [°]", "θ_T upper [°]", "i lower [°]", "i upper [°]")
                cols = (r.t, r.theta_D, r.theta_T_lower, r.theta_T_upper, lo, hi)
            else:
                head = ("t [s]", "θ_D [°]", "θ_T [°]", "i [°]")
                cols = (r.t, r.theta_D, r.theta_T, r.i)
            cols = [np.ma.filled(np.ma.asarray(c, dtype=float), np.nan) for c in cols]
            rows = "".join("<tr>" + "".join(f"<td>{c[j]:.4g}</td>" for c in cols) + "</tr>" for j in idx)
            parts.append(f"<table><caption>{title}</caption><thead><tr>"
                         + "".join(f'<th scope="col">{h}</th>' for h in head)
                         + f"</tr></thead><tbody>{rows}</tbody></table>")
    return "".join(parts) or "<p>No curve is plotted.</p>"


class CurvesView(Steps):
    """The curves of one session, with its readouts and preset buttons."""

    def _made(self, apply_preset, apply_settings=None, shown=None):
        # shown: (view, t, x_axis) that the first plots() will show, if known: the figures
        # are then copied already showing it, and that first plots() leaves them as they are
        self.figures = Figures.copied(shown)
        self.figures.watch_zoom()  # per session (a copied template holds no callback)
        self._shown = shown
        yield
        self._presets = None
        self.tours = TourPanel(apply_settings, self._place_tour) if apply_settings is not None else None
        self.volume = None  # the eps_v plot, built the first time a view has chi > 0
        self._volume_row = None  # its row, then (after the curves' rows)
        self._main = None  # the main column, once laid out
        self.notes = panes.Alert("", alert_type="warning", visible=False, margin=(0, 10),
                                 css_classes=["rpam-notes"])
        # the text is HTML we write (escaped), not Markdown: rendering Markdown is ~1 ms of
        # each change on the server, and half of one of each session's opening per pane
        self.caption = panes.HTML("", css_classes=["rpam-caption"], margin=(0, 10))
        # the averaged i of every curve, then what was solved (one pane: :meth:`text`)
        self.readout = panes.HTML("", css_classes=["rpam-readout"], margin=(0, 10), width=420)
        self.cursor_readout = panes.HTML("", css_classes=["rpam-cursor"], margin=(0, 10))
        # the plots in words (rpam.describe_plots), a live region read when it changes
        # (views/a11y.py), and the "Data table" of what is plotted, made when first opened
        self.alt = panes.HTML("", css_classes=["rpam-alt"], margin=(0, 10), sizing_mode="stretch_width")
        self.table_toggle = pn.widgets.Toggle(**label("Data table of what is plotted"), value=False, width=300,
                                              css_classes=["rpam-table-toggle"], margin=(5, 10))
        self.table = None
        self._x_axis = "t"
        self._last = None
        self.table_toggle.param.watch(self._on_table, "value")
        one_message(self.table_toggle)
        self._present = False
        # the presets: one group of buttons (one Bokeh model, not seven), the one pressed
        # showing the preset the settings are, until a setting is changed (:meth:`show_preset`)
        self._apply_preset = apply_preset
        self._showing = False
        self.presets = PresetButtons(
            options={rpam.PRESETS[n]["title"]: n for n in PRESET_NAMES}, value=None,
            width=PRESET_WIDTH * len(PRESET_NAMES), margin=(2, 2), css_classes=["rpam-presets"])
        self.presets.param.watch(self._on_preset, "value")
        one_message(self.presets)

    def _on_preset(self, event):
        if not self._showing and event.new is not None:
            self._apply_preset(event.new)  # which presses its button, or none if it failed

    def show_preset(self, name):
        """Press the button of preset ``name`` (None: none), without applying it."""
        if self.presets.value != name:
            self._showing = True
            try:
                self.presets.value = name
            finally:
                self._showing = False

    def _place_tour(self, area):
        if self._presets is not None:  # else panel() places it when the page is laid out
            self._presets.append(area)

    # --- updates ----------------------------------------------------------------------------
    def plots(self, view, t, x_axis):
        """New data for every figure and the cursor markers at time ``t`` [s]."""
        if x_axis != self._x_axis:  # the words and the table of the i plot follow its x
            self._x_axis = x_axis
            if self._last is not None:
                self._words(self._last)
        shown, self._shown = self._shown, None
        if shown is None or shown[0] is not view or (shown[1], shown[2]) != (t, x_axis):
            self.figures.update(view, x_axis)
            self.figures.update_cursor(view, t, x_axis)
        show = has_volume(view)
        if show and self.volume is None:
            self.volume = VolumeFigure()
            self._volume_row = pn.Row(panes.Figure(self.volume.fig, sizing_mode="stretch_width"),
                                      sizing_mode="stretch_width", visible=False)
            if self._main is not None:
                self._main.append(self._volume_row)
        if self.volume is not None:
            self.volume.update(view)
            self._volume_row.visible = show and not self._present

    def drawn(self):
        """The first solve is over: every later plots() draws, whatever it is given."""
        self._shown = None

    def cursor(self, view, t, x_axis):
        self.figures.update_cursor(view, t, x_axis)
        self.cursor_text(view, t)

    def text(self, view, t):
        """The readouts of ``view``: the averaged i of every curve, notes, status, cursor."""
        lo, hi = view.params["window"]
        items = []
        for m, rows in view.mean_i.items():
            title = rpam.MODELS[m].title
            for value, mean, msg in rows:
                who = title if value is None else f"{title}, {family_text(view.family, value)}"
                if mean is not None:
                    items.append(f"{who}: ⟨i⟩ = {mean:.4f}°")
                elif m != "free-rotating":
                    items.append(f"{who}: no average — {msg}")
        if not view.mean_i:
            items.append("no model shown")
        status = paragraph(
            f"Solved: t_end = {_fmt(view.params['t_end'])} s, "
            f"{sum(len(b) for b in view.curves.values())} curve(s), "
            f"total rotation of θ_D {float(rpam.rotation_of(view.flow)[-1]):.6g}°."
        )
        self.readout.object = (
            f"<p><strong>Averaged i over {lo:g}°–{hi:g}° of rotation</strong> (rpam.window_mean_i)</p>"
            "<ul>" + "".join(f"<li>{html.escape(x)}</li>" for x in items) + "</ul>" + status)
        notes = "\n\n".join(view.notes)
        self.notes.object = notes
        self.notes.visible = bool(notes) and not self._present  # the plots carry a short note
        self.cursor_text(view, t)
        self._words(view)

    def _words(self, view):
        """The plots in words and (if shown) the data table, for ``view``."""
        self._last = view
        words = rpam.describe_plots(view, self._x_axis)
        self.alt.object = ("<p><strong>The plots in words</strong> (rpam.describe_plots)</p>"
                           + "".join(paragraph(words[k]) for k in ("theta", "i", "strain")))
        if self.table is not None and self.table.visible:
            self.table.object = data_table(view, self._x_axis)

    def _on_table(self, event):
        if self.table is None:
            self.table = panes.HTML("", css_classes=["rpam-data-table"], margin=(0, 10),
                                    sizing_mode="stretch_width", visible=False)
            self._extra.append(self.table)
        if event.new and self._last is not None:
            self.table.object = data_table(self._last, self._x_axis)
        self.table.visible = event.new

    def cursor_text(self, view, t):
        s = rpam.state_at(view.flow, t)
        self.cursor_readout.object = paragraph(
            f"t = {s['t']:.4g} s, θ_D = {s['theta_D']:.4g}°, θ_E = {s['theta_E']:.4g}°, "
            f"E = ({s['E_alpha']:.4g}, {s['E_beta']:.4g}), D = ({s['D_alpha']:.4g}, {s['D_beta']:.4g}) 1/s"
        )

    def release(self):
        self.figures.release()

    # --- layout -----------------------------------------------------------------------------
    def panel(self, controls, sidebar):
        """The curves tab's main column (the sidebar beside it is ``sidebar``)."""
        w, m = controls.widgets, controls.messages
        f = self.figures
        self._sidebar = sidebar
        self._widgets, self._messages, self._hidden_by_fold = w, m, set()
        self._title = panes.HTML('<h1 style="font-size: 1.5em">RPAM explorer — Jiang &amp; Harris, '
                                 'double-shearing type models</h1>', margin=(0, 10), sizing_mode="stretch_width")
        self._panes = {name: panes.Figure(fig, sizing_mode="stretch_width")
                       for name, fig in (("strain", f.strain), ("theta", f.with_key("theta")),
                                         ("dev", f.with_key("dev")))}
        self._rows = (pn.Row(sizing_mode="stretch_width"), pn.Row(sizing_mode="stretch_width"))
        self._strain_shown, self._strain_slot = False, None  # (_strain_or_slot)
        self.show_controls = pn.widgets.Toggle(**label("Controls"), value=True, width=90,
                                               css_classes=["rpam-show-controls"])
        self.show_controls.param.watch(lambda e: self._show_controls(e.new), "value")
        self._compact = False
        one_message(self.show_controls)
        presets = pn.Column(
            # a Row that wraps (Panel's FlexBox is a ReactiveHTML: a template compiled and
            # its stylesheets for every session, 4 % of a session's build in-process)
            pn.Row(panes.HTML("<b>Presets — the paper's figures:</b>", margin=(0, 10)),
                   self.presets, *([self.tours.button] if self.tours else []),
                   w["layout"], self.show_controls,
                   styles={"flex-wrap": "wrap", "align-items": "center"}, sizing_mode="stretch_width"),
            self.caption, *([self.tours.area] if self.tours and self.tours.area is not None else []),
        )
        self._presets = presets
        tops = [m[c] for c in TOP_MESSAGES if c in m]  # those made before the layout
        # the player and the i plot's x beside it, or under it where the page is narrow
        player = pn.Row(w["cursor"], pn.Column(w["x_axis"], self.cursor_readout),
                        styles={"flex-wrap": "wrap"}, sizing_mode="stretch_width")
        self._player = player
        # the phone's and tablet's one column: the sidebar under the presets (a drawer), the
        # readouts and the strain path under the two curve plots (arrange)
        self._extra = pn.Column(self.alt, self.table_toggle, sizing_mode="stretch_width")
        main = pn.Column(
            self._title, presets, *tops, self.notes, player,
            *self._rows, self._extra,
            *([self._volume_row] if self._volume_row is not None else []),
            sizing_mode="stretch_width",
        )
        self._main = main
        self._outer = None  # the Explorer tab's row (sidebar, main), set by the explorer

        def place_top(c, pane):  # one made later: after the preset bar, "other" after "url"
            anchor = m["url"] if c == "other" and "url" in m else presets
            main.insert(main.objects.index(anchor) + 1, pane)

        controls.place_top = place_top
        return main

    def presets_layouts(self):
        """The layouts of the preset bar, each before those inside it (once laid out)."""
        return [self._presets, self._presets[0]]

    def arrange(self, layout):
        """``"full"``: the strain circle and θ_T–θ_D above, i and the readouts below.
        ``"presentation"`` (a 1280×720 projector): θ_T–θ_D and i side by side in larger type,
        the controls folded away (the Controls button shows them).
        ``"phone"`` and ``"tablet"``: one column, θ_T–θ_D and i full width under φ, h, θ_T⁰,
        the presets and the player, the other controls in a drawer (the Controls button),
        the readouts and the strain path last; larger type, no drag tool active (a finger's
        drag scrolls the page; the toolbar's pan tool turns it on)."""
        p, top, bottom = self._panes, *self._rows
        present = layout == "presentation"
        compact = layout in COMPACT
        if present:
            top.objects, bottom.objects = [p["theta"], p["dev"]], []
        elif compact:
            top.objects, bottom.objects = [p["theta"]], [p["dev"]]
        else:
            top.objects, bottom.objects = [p["strain"], p["theta"]], [p["dev"], self.readout]
            self._strain_shown = True
        extra = [self.readout, self._strain_or_slot()] if compact else []
        extra += [self.alt, self.table_toggle, *([self.table] if self.table is not None else [])]
        if self._extra.objects != extra:
            self._extra.objects = extra
        _assign_param(self.readout, "width", None if compact else 420)
        _assign_param(self.readout, "sizing_mode", "stretch_width" if compact else None)
        self._one_column(compact)
        # the projector's screen holds the plots alone: their words are still read (kept in the
        # page, out of sight), the data table's button hidden
        _assign_param(self.alt, "styles", SR_ONLY if present else {})
        _assign_param(self.table_toggle, "visible", not present)
        if self.table is not None:
            _assign_param(self.table, "visible", not present and self.table_toggle.value)
        self._present = present
        if self.volume is not None:
            self._volume_row.visible = not present and bool(self.volume.src.data["xs"])
        self._title.visible = not present
        self.caption.visible = not present
        self.notes.visible = bool(self.notes.object) and not present
        folded = present or compact
        if self.show_controls.value == folded:
            self.show_controls.value = not folded
        else:
            self._show_controls(self.show_controls.value)
        self.figures.present("phone" if layout == "phone" else present or layout == "tablet")
        self.figures.touch(compact)
        if self._strain_slot is not None and not self._strain_shown:  # as high as what it holds for
            _assign_param(self._strain_slot, "height", self.figures.strain.height)

    def _strain_or_slot(self):
        """The strain path's pane in one column, or, in a session opened in one column whose
        page has not yet been scrolled near it, the slot that holds its place: the strain
        path is below the fold of a phone and of a tablet (after both curve plots and the
        readouts), and leaving its figure out of the page that opens made the curve plots of a
        throttled phone appear sooner (benchmarks/NOTES.md). The page's script
        (:data:`STRAIN_LATER`) presses the slot's button as the page is scrolled to within
        a screen of it or past it; the button also shows it by keyboard or touch. A session
        not served (a notebook's) shows it at once."""
        if self._strain_shown or not served():  # (a notebook's explorer has no page script)
            return self._panes["strain"]
        if self._strain_slot is None:
            button = pn.widgets.Button(**label("Show the strain path"), sizing_mode="stretch_width",
                                       css_classes=["rpam-strain-later"], margin=(10, 10))
            button.on_click(lambda e: self.show_strain())
            self._strain_slot = pn.Column(button, height=self.figures.strain.height,
                                          sizing_mode="stretch_width", css_classes=["rpam-strain-slot"])
        return self._strain_slot

    def show_strain(self):
        """The strain path's figure in the page, in place of its slot (once)."""
        if self._strain_shown:
            return
        self._strain_shown = True
        slot, objects = self._strain_slot, list(self._extra.objects)
        if slot in objects:
            objects[objects.index(slot)] = self._panes["strain"]
            self._extra.objects = objects

    def _one_column(self, compact):
        """The sidebar beside the main column, or (``compact``) in it under the presets."""
        outer, main, side = self._outer, self._main, self._sidebar
        if compact == self._compact or outer is None:
            return
        self._compact = compact
        # a Row is at least as wide as its objects together (Bokeh's layout): in one column
        # the objects of the preset bar and of the player's row go one under another
        bar = self._presets[0]
        if compact:
            outer.objects = [main]
            main.insert(main.objects.index(self._presets) + 1, side)
            _assign_param(self.presets, "width", None)
            _assign_param(self.presets, "sizing_mode", "stretch_width")
            _unrow(self._presets, bar, 1)
            _unrow(main, self._player, 1)
        else:
            _rerow(main, self._player)
            _rerow(self._presets, bar)
            main.remove(side)
            outer.objects = [side, main]
            _assign_param(self.presets, "sizing_mode", None)
            _assign_param(self.presets, "width", PRESET_WIDTH * len(PRESET_NAMES))

    def _show_controls(self, on):
        """The Controls button: the sidebar shown or hidden; in one column, the drawer: every
        control but φ, h and θ_T⁰ (always shown) folded or shown."""
        side = self._sidebar
        if not self._compact:
            for obj in self._hidden_by_fold:
                obj.visible = True
            self._hidden_by_fold = set()
            _assign_param(side, "visible", on)
            return
        _assign_param(side, "visible", True)
        keep = set(self._always_shown())
        for obj in side.objects:
            if obj in keep:
                continue
            if on and obj in self._hidden_by_fold:
                obj.visible = True
            elif not on and obj.visible:
                obj.visible = False
                self._hidden_by_fold.add(obj)
        if on:
            self._hidden_by_fold = set()

    def _always_shown(self):
        """The sidebar's objects shown in one column with the drawer folded: φ, h, θ_T⁰
        (and their messages, if any)."""
        w, m = self._widgets, self._messages
        return [w[n] for n in ("phi", "h", "theta0")] + [m[n] for n in ("phi", "h", "theta0") if n in m]
