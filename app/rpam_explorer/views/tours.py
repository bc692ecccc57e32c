"""Guided tours of the paper's figures (rpam.TOURS, data in rpam/tours.toml): a few steps
per figure, each a sentence of what to look at, the settings it makes (Next and Back move
through them) and a claim the student can check, stated with numbers rpam computed and
checked by rpam (:func:`rpam.evaluate`). The panel is built when the tour button is first
pressed, so a session that takes no tour pays for one button.
"""

from __future__ import annotations

import html

import panel as pn

import rpam

from ..compat_versions import button_color, label
from ..patches import panes
from ..patches.workarounds import one_message, served
from .plots import MODEL_ORDER


def _next_message(fn, *args):
    """``fn(*args)`` in a message of its own, after the one being made (at once when not
    served). A change of the page's layout (new widgets, new text, a button enabled) that
    arrives in the same message as new plot data made BokehJS paint the free-rotating band's
    patches with the indices of their old data ("Out of bounds" in the page); the explorer's
    own text goes out after its plots for the same reason (explorer.py, TEXT_DELAY_MS)."""
    doc = pn.state.curdoc if served() else None
    if doc is None:
        fn(*args)
        return

    def run():
        from panel.io import hold
        from panel.io.state import set_curdoc

        with set_curdoc(doc), hold(doc):
            fn(*args)

    doc.add_next_tick_callback(run)


def explorer_settings(step):
    """The explorer's settings for a tour step (rpam.step_parameters, renamed to the
    session state's parameters; no value is changed)."""
    p = rpam.step_parameters(step)
    out = {"models": [m for m in MODEL_ORDER if m in p["models"]], "method": "adaptive", "flow": "rpam",
           "phi": float(p["phi"]), "h": float(p["h"]), "theta0": float(p["theta0"]),
           "A": float(p["A"]), "omega": float(p["omega"]), "duration": p["duration"],
           "t_end": float(p["t_end"]), "rotation": float(p["rotation"]), "x_axis": p["x_axis"]}
    if p["family"]:
        out["family"] = p["family"]
        out["family_values"] = ", ".join(f"{v:g}" for v in p["values"])
    else:
        out["family"] = "none"
    lo, hi = p["window"]
    out["window_lo"], out["window_hi"] = float(lo), float(hi)
    return out


def step_html(step, claim):
    """One step as HTML: where it is in the tour, what to look at, and its checked claim."""
    tour = rpam.get_tour(step.tour)
    mark = "✓ holds" if claim.holds else "✗ does not hold"
    return (f"<p><strong>{html.escape(tour.title)}</strong> — step {step.index} of {len(tour.steps)}: "
            f"<strong>{html.escape(step.title)}</strong></p>"
            f"<p>{html.escape(step.look)}</p>"
            f"<p><em>Check:</em> {html.escape(claim.text)} "
            f"<span class='rpam-claim-{'ok' if claim.holds else 'bad'}'>({mark}, checked by rpam)</span></p>")


class TourPanel:
    """The tour controls of one session: a button, then (once pressed) the tour picker,
    Back / Next and the current step."""

    def __init__(self, apply_settings, place):
        """``place(area)`` puts the tour's panel into the page (called once, when built)."""
        self._apply = apply_settings
        self._place = place
        self.button = pn.widgets.Button(**label("Guided tour"), width=110, css_classes=["rpam-tour-button"])
        self.button.on_click(self._on_button)
        one_message(self.button)
        self.area = None
        self.tour = None
        self.k = 0
        self._built = False

    def _build(self):
        names = {f"{rpam.get_tour(n).figure}: {rpam.get_tour(n).title}": n for n in rpam.TOURS}
        self.pick = pn.widgets.Select(options=names, value=next(iter(names.values())), width=380,
                                      css_classes=["rpam-tour-pick"])
        self.back = pn.widgets.Button(**label("◀ Back"), width=80, css_classes=["rpam-tour-back"])
        self.next = pn.widgets.Button(**label("Next ▶"), width=80, **button_color("primary"),
                                      css_classes=["rpam-tour-next"])
        self.pick.param.watch(lambda e: self.start(e.new), "value")
        self.back.on_click(lambda e: self.go(self.k - 1))
        self.next.on_click(lambda e: self.go(self.k + 1))
        for w in (self.pick, self.back, self.next):
            one_message(w)
        self.text = panes.HTML("", css_classes=["rpam-tour-text"], margin=(0, 10),
                               sizing_mode="stretch_width")
        self.area = pn.Column(pn.Row(self.pick, self.back, self.next), self.text,
                              sizing_mode="stretch_width", css_classes=["rpam-tour"])
        self._place(self.area)
        self._built = True

    def _on_button(self, event=None):
        """Show the tour (built, placed and started the first time), or hide it."""
        if not self._built:
            self._build()
            _next_message(self.start, self.pick.value)
        else:
            self.area.visible = not self.area.visible

    def start(self, name):
        """Begin the tour of preset ``name`` at its first step."""
        if not self._built:
            self._build()
        self.tour = rpam.get_tour(name)
        if self.pick.value != name:
            self.pick.value = name
        self.go(0)

    def go(self, k):
        """Show step ``k`` (0-based, clipped) and make its settings."""
        steps = self.tour.steps
        self.k = max(0, min(k, len(steps) - 1))
        step = steps[self.k]
        ok = self._apply(explorer_settings(step))
        claim = rpam.evaluate(step)
        _next_message(self._show, step, claim, ok)
        return claim

    def _show(self, step, claim, ok):
        self.text.object = step_html(step, claim) + (
            "" if ok else "<p>The explorer could not make these settings (see the message).</p>")
        self.back.disabled = self.k == 0
        self.next.disabled = self.k == len(self.tour.steps) - 1
