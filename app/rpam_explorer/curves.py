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

from .plots import Figures, family_text
from .workarounds import one_message

#: Presets offered (the paper's figure set-ups of rpam.PRESETS), in the paper's order.
PRESET_NAMES = ("fig1", "fig2a", "fig2b", "fig3", "fig4a", "fig4b", "fig5")


def _fmt(v):
    return f"{v:.6g}"


def paragraph(text):
    """Plain text as one HTML paragraph (escaped)."""
    return f"<p>{html.escape(text)}</p>"


def preset_caption(p):
    """One line under the preset buttons: the figure, what it shows, and where it is checked."""
    sec = p.get("section", "")
    return (f"**{p['title']}** — {p['caption']}. (Paper §{sec}; see `REPRODUCTION.md` §{sec}.)")


class CurvesView:
    """The curves of one session, with its readouts and preset buttons."""

    def __init__(self, apply_preset):
        self.figures = Figures()
        self.notes = pn.pane.Alert("", alert_type="warning", visible=False, margin=(0, 10),
                                   css_classes=["rpam-notes"])
        self.caption = pn.pane.Markdown("", css_classes=["rpam-caption"], margin=(0, 10))
        # the text that changes with every solve is HTML we write (escaped), not Markdown:
        # rendering Markdown is ~1 ms of each change on the server
        self.readout = pn.pane.HTML("", css_classes=["rpam-readout"], margin=(0, 10))
        self.cursor_readout = pn.pane.HTML("", css_classes=["rpam-cursor"], margin=(0, 10))
        self.status = pn.pane.HTML("", css_classes=["rpam-status"], margin=(0, 10))
        self.preset_buttons = []
        for name in PRESET_NAMES:
            p = rpam.PRESETS[name]
            b = pn.widgets.Button(label=p["title"], width=62, margin=(2, 2), css_classes=[f"preset-{name}"])
            b.on_click(lambda e, n=name: apply_preset(n))
            one_message(b)
            self.preset_buttons.append(b)

    # --- updates ----------------------------------------------------------------------------
    def plots(self, view, t, x_axis):
        """New data for every figure and the cursor markers at time ``t`` [s]."""
        self.figures.update(view, x_axis)
        self.figures.update_cursor(view, t, x_axis)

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
        self.readout.object = (
            f"<p><strong>Averaged i over {lo:g}°–{hi:g}° of rotation</strong> (rpam.window_mean_i)</p>"
            "<ul>" + "".join(f"<li>{html.escape(x)}</li>" for x in items) + "</ul>")
        notes = "\n\n".join(view.notes)
        self.notes.object = notes
        self.notes.visible = bool(notes)
        self.status.object = paragraph(
            f"Solved: t_end = {_fmt(view.params['t_end'])} s, "
            f"{sum(len(b) for b in view.curves.values())} curve(s), "
            f"total rotation of θ_D {float(rpam.rotation_of(view.flow)[-1]):.6g}°."
        )
        self.cursor_text(view, t)

    def cursor_text(self, view, t):
        s = rpam.state_at(view.flow, t)
        self.cursor_readout.object = paragraph(
            f"t = {s['t']:.4g} s, θ_D = {s['theta_D']:.4g}°, θ_E = {s['theta_E']:.4g}°, "
            f"E = ({s['E_alpha']:.4g}, {s['E_beta']:.4g}), D = ({s['D_alpha']:.4g}, {s['D_beta']:.4g}) 1/s"
        )

    def release(self):
        self.figures.release()

    # --- layout -----------------------------------------------------------------------------
    def panel(self, controls):
        w, m = controls.widgets, controls.messages
        f = self.figures
        presets = pn.Column(
            pn.pane.Markdown("**Presets — the paper's figures:**", margin=(0, 10)),
            pn.Row(*self.preset_buttons),
            self.caption,
        )
        return pn.Column(
            pn.pane.Markdown("## RPAM explorer — Jiang & Harris, double-shearing type models", margin=(0, 10)),
            presets, m["url"], m["other"], self.notes,
            pn.Row(pn.Column(pn.pane.Markdown("**Time cursor**", margin=(0, 10)), w["cursor"]),
                   pn.Column(w["x_axis"], self.cursor_readout)),
            pn.Row(pn.pane.Bokeh(f.strain, sizing_mode="stretch_width"),
                   pn.pane.Bokeh(f.theta, sizing_mode="stretch_width"),
                   sizing_mode="stretch_width"),
            pn.Row(pn.pane.Bokeh(f.dev, sizing_mode="stretch_width"),
                   pn.Column(self.readout, self.status, width=420),
                   sizing_mode="stretch_width"),
            sizing_mode="stretch_width",
        )
