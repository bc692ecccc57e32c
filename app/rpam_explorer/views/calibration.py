"""The calibration view: the h of the revised double-shearing model that gives a measured
averaged deviation i (rpam.calibrate_h, paper §4.6, Fig 6), for the explorer's φ, θ_T⁰, A
and ω; "Use this h" moves the explorer there. Built when its tab is first shown.
"""

from __future__ import annotations

import numpy as np
import panel as pn
from bokeh.models import ColumnDataSource, Label
from bokeh.palettes import Viridis256, linear_palette
from bokeh.plotting import figure

import rpam

from ..compat_versions import button_color, label
from ..patches import panes
from ..patches.workarounds import one_message
from .plots import MODEL_ORDER

INTRO = ("## Calibrate h\nThe h of the revised double-shearing model that gives a measured "
         "averaged deviation i over 120°–720° of rotation (paper §4.6, Fig 6), for the "
         "explorer's φ, θ_T⁰, A and ω.")


def calibration_text(c):
    """The result of rpam.calibrate_h, one paragraph."""
    lo, hi = c.window
    return (
        f"**h = {c.h:.5g}** gives ⟨i⟩ = {c.i_at_h:.4f}° over {lo:g}°–{hi:g}° of rotation "
        f"(φ = {c.phi:g}°, θ_T⁰ = {c.theta0:g}°); any h in [{c.h_low:.5g}, {c.h_high:.5g}] keeps "
        f"⟨i⟩ within {c.i_target:g} ± {c.tol:g}°. The response locks from h = {c.h_lock:.5g} "
        f"(⟨i⟩ = {c.i_lock:.4g}° there)."
    )


def fig6_data(curves):
    """The lines of Fig 6 (rpam.fig6_curves): one per averaged i, in a multi_line source."""
    colours = linear_palette(Viridis256[:220], max(len(curves.i_target), 2))
    xs, ys, colour, label = [], [], [], []
    for k, i in enumerate(curves.i_target):
        xs.append(np.asarray(curves.phi))
        ys.append(np.asarray(curves.h[k]))
        colour.append(colours[k])
        label.append(f"⟨i⟩ = {i:g}°")
    return {"xs": xs, "ys": ys, "color": colour, "label": label}


class Fig6Chart:
    """Fig 6 of the paper: h against φ for the averaged i values of the Fig 6 preset
    (θ_T⁰ = 45°, A = 0.04π 1/s, ω = 0.1π rad/s, 120°–720° of rotation), with the session's
    (φ, h) marked; the mark follows the sliders (only its two numbers are sent)."""

    def __init__(self, state):
        curves = rpam.fig6_curves()  # once per process (rpam keeps it: immutable)
        self.curves = curves
        s = curves.settings
        self.fig = figure(title="Fig 6: h for an averaged i (revised double-shearing, rpam.fig6_curves)",
                          x_axis_label="φ, angle of internal friction [°]", y_axis_label="h [-]",
                          height=380, width=620, tools="pan,wheel_zoom,box_zoom,reset,save",
                          toolbar_location="above", name="fig-fig6")
        self.src = ColumnDataSource(fig6_data(curves), name="fig6-curves")
        self.fig.multi_line("xs", "ys", color="color", legend_field="label", line_width=2, source=self.src)
        self.now = ColumnDataSource({"x": [float(state.phi)], "y": [float(state.h)]}, name="fig6-now")
        self.fig.scatter("x", "y", source=self.now, size=12, marker="x", line_width=3, color="#d62728",
                         legend_label="this session's (φ, h)")
        self.fig.legend.location = "top_left"
        self.fig.add_layout(Label(x=8, y=8, x_units="screen", y_units="screen", text_font_size="9pt",
                                  text=f"θ_T⁰ = {s['theta0']:g}°, window {s['window'][0]:g}°–{s['window'][1]:g}°, "
                                       f"tolerance ±{curves.tol:g}° (the paper's settings)"))
        state.param.watch(self._on_slider, ["phi", "h"])
        self.state = state

    def _on_slider(self, *events):
        x, y = float(self.state.phi), float(self.state.h)
        if list(self.now.data["x"]) != [x] or list(self.now.data["y"]) != [y]:
            self.now.data = {"x": [x], "y": [y]}


class CalibrationView:
    """The calibration tab of one session."""

    def __init__(self, state):
        self.state = state
        self.chart = Fig6Chart(state)
        W = pn.widgets
        sl = dict(width=300)
        self.widgets = {
            "i_target": W.FloatInput.from_param(state.param.i_target, css_classes=["rpam-i_target"], **sl),
            "cal_tol": W.FloatInput.from_param(state.param.cal_tol, css_classes=["rpam-cal_tol"], **sl),
        }
        self.button = W.Button(**label("Calibrate h (rpam.calibrate_h)"), **button_color("primary"), width=300,
                               css_classes=["rpam-calibrate"])
        self.button.on_click(lambda e: self.calibrate())
        self.use_h = W.Button(**label("Use this h in the explorer"), width=300, disabled=True,
                              css_classes=["rpam-use-h"])
        self.use_h.on_click(lambda e: self.apply())
        self.result = panes.Markdown("", css_classes=["rpam-calibration"], margin=(0, 10))
        self.message = panes.Alert("", alert_type="danger", visible=False,
                                   css_classes=["rpam-message", "rpam-msg-calibrate"])
        self.calibration = None
        for w in [*self.widgets.values(), self.button, self.use_h]:
            one_message(w)

    def calibrate(self):
        """rpam.calibrate_h for the current phi, theta0, A, omega and the target i."""
        s = self.state
        try:
            c = rpam.calibrate_h(s.phi, s.i_target, s.cal_tol, theta0=s.theta0, A=s.A, omega=s.omega)
        except rpam.ParameterError as err:
            self.calibration = None
            self.message.param.update(object=str(err), visible=True)
            self.result.object = ""
            self.use_h.disabled = True
            return None
        self.calibration = c
        self.message.param.update(object="", visible=False)
        self.result.object = calibration_text(c)
        self.use_h.disabled = False
        return c

    def apply(self):
        """The calibrated h into the explorer, with its window and the revised model shown."""
        c, s = self.calibration, self.state
        if c is None:
            return
        models = list(s.models)
        if "revised-double-shearing" not in models:
            models.append("revised-double-shearing")
        s.param.update(h=c.h, models=[m for m in MODEL_ORDER if m in models],
                       window_lo=c.window[0], window_hi=c.window[1], duration="rotation",
                       rotation=max(s.rotation, c.window[1]))

    def release(self):
        self.calibration = None

    def panel(self):
        return pn.Row(
            pn.Column(panes.Markdown(INTRO, margin=(0, 10)), self.widgets["i_target"],
                      self.widgets["cal_tol"], self.button, self.message, self.result, self.use_h),
            panes.Figure(self.chart.fig))
