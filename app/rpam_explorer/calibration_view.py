"""The calibration view: the h of the revised double-shearing model that gives a measured
averaged deviation i (rpam.calibrate_h, paper §4.6, Fig 6), for the explorer's φ, θ_T⁰, A
and ω; "Use this h" moves the explorer there. Built when its tab is first shown.
"""

from __future__ import annotations

import panel as pn

import rpam

from .plots import MODEL_ORDER
from .workarounds import one_message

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


class CalibrationView:
    """The calibration tab of one session."""

    def __init__(self, state):
        self.state = state
        W = pn.widgets
        sl = dict(width=300)
        self.widgets = {
            "i_target": W.FloatInput.from_param(state.param.i_target, css_classes=["rpam-i_target"], **sl),
            "cal_tol": W.FloatInput.from_param(state.param.cal_tol, css_classes=["rpam-cal_tol"], **sl),
        }
        self.button = W.Button(label="Calibrate h (rpam.calibrate_h)", color="primary", width=300,
                               css_classes=["rpam-calibrate"])
        self.button.on_click(lambda e: self.calibrate())
        self.use_h = W.Button(label="Use this h in the explorer", width=300, disabled=True,
                              css_classes=["rpam-use-h"])
        self.use_h.on_click(lambda e: self.apply())
        self.result = pn.pane.Markdown("", css_classes=["rpam-calibration"], margin=(0, 10))
        self.message = pn.pane.Alert("", alert_type="danger", visible=False,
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
        return pn.Column(pn.pane.Markdown(INTRO, margin=(0, 10)), self.widgets["i_target"],
                         self.widgets["cal_tol"], self.button, self.message, self.result, self.use_h)
