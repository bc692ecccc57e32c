"""The lock-map view: the rotation number over (a, b) (rpam.default_lock_map, computed
once per process by rpam and read-only) with the lock boundary, and where the explorer's
current parameters put the two rate models (rpam.where). Built when its tab is first
shown; every number comes from rpam, and the figure is updated in place.
"""

from __future__ import annotations

import numpy as np
import panel as pn
from bokeh.models import ColorBar, ColumnDataSource, HoverTool, LinearColorMapper
from bokeh.palettes import Viridis256
from bokeh.plotting import figure

import rpam

from ..patches import panes
from .plots import COLOURS, MARKERS

RATE_MODELS = ("double-shearing", "revised-double-shearing")

INTRO = ("## Lock map\nUnder the designed field both rate models reduce to one forced phase "
         "equation, du/dτ = 1 + a cos u − b cos τ (see `docs/theory.md`). Where ρ = 0 the "
         "stress axes lock to the strain-rate axes (the paper's *stable delayed*); elsewhere "
         "θ_T slips by whole turns. The markers move with the explorer's φ, h, A and ω.")


class LockFigure:
    """The rotation number rho over (a, b) with the lock boundary |a| = a_c(b), and where the
    current parameters of the two rate models sit."""

    def __init__(self):
        m = rpam.default_lock_map()  # computed once per process by rpam, read-only
        self.map = m
        a0, a1, b0, b1 = float(m.a[0]), float(m.a[-1]), float(m.b[0]), float(m.b[-1])
        self.fig = figure(
            title="Lock map of du/dτ = 1 + a cos u − b cos τ: rotation number ρ (0 = locked, θ_T follows θ_D)",
            x_axis_label="a [-]  (revised: b·h/sin φ;  double-shearing: −b/sin φ)",
            y_axis_label="b = A/ω [-]", x_range=(a0, a1), y_range=(b0, b1),
            height=520, sizing_mode="stretch_width", tools="pan,wheel_zoom,box_zoom,reset,save",
            name="fig-lockmap",
        )
        self.fig.toolbar.logo = None
        mapper = LinearColorMapper(palette=Viridis256, low=0.0, high=float(np.nanmax(m.rho)) or 1.0)
        img = self.fig.image(image=[np.asarray(m.rho)], x=a0, y=b0, dw=a1 - a0, dh=b1 - b0,
                             color_mapper=mapper)
        self.fig.add_tools(HoverTool(renderers=[img], tooltips=[("a", "$x{0.000}"), ("b", "$y{0.000}"),
                                                                ("ρ", "@image{0.0000}")]))
        self.fig.add_layout(ColorBar(color_mapper=mapper, title="ρ [-]"), "right")
        ac = np.asarray(m.a_c)
        b = np.asarray(m.b)
        self.fig.line(ac, b, color="white", line_width=2, legend_label="a = ±a_c(b), lock boundary")
        self.fig.line(-ac, b, color="white", line_width=2)
        self.src_points = ColumnDataSource({"a": [], "b": [], "color": [], "marker": [], "label": []},
                                           name="lockmap-points")
        pts = self.fig.scatter("a", "b", source=self.src_points, size=14, color="color", marker="marker",
                               line_color="white", line_width=2, legend_field="label")
        self.fig.add_tools(HoverTool(renderers=[pts], tooltips=[("", "@label")]))
        self.fig.legend.location = "top_left"

    def update(self, points):
        """``points``: the rpam.LockPoint of each rate model shown (or a message string)."""
        data = {"a": [], "b": [], "color": [], "marker": [], "label": []}
        for model, p in points.items():
            if isinstance(p, str):
                continue
            data["a"].append(p.a)
            data["b"].append(p.b)
            data["color"].append(COLOURS[model])
            data["marker"].append(MARKERS[model])  # the model by its shape too, not by colour alone
            data["label"].append(f"{rpam.MODELS[model].title}: {p.state}")
        self.src_points.data = data


def lock_points(explorer_settings, models):
    """rpam.where for each rate model of the view, or the solver's message."""
    s = explorer_settings
    out = {}
    for m in RATE_MODELS:
        if m not in models:
            continue
        try:
            out[m] = rpam.where(m, phi=s["phi"], h=s["h"] if m == "revised-double-shearing" else None,
                                A=s["A"], omega=s["omega"], theta0=s["theta0"])
        except rpam.ParameterError as err:
            out[m] = str(err)
    return out


def lock_text(points):
    lines = ["**Where the current parameters sit** (rpam.where; mean i over 120°–720° of rotation)", ""]
    if not points:
        lines.append("- show the double-shearing or the revised double-shearing model to place it on the map")
    for m, p in points.items():
        title = rpam.MODELS[m].title
        if isinstance(p, str):
            lines.append(f"- {title}: {p}")
        else:
            lines.append(
                f"- {title}: a = {p.a:.5g}, b = {p.b:.5g}, a_c(b) = {p.a_c:.5g} → **{p.state}**, "
                f"ρ = {p.rho:.4g} (± {p.rho_err:.1g}), ⟨i⟩ = {p.mean_i:.4f}°"
            )
    return "\n".join(lines)




class LockMapView:
    """The lock-map tab of one session: the map, and the text of where the models sit."""

    def __init__(self, state):
        self.state = state
        self.figure = LockFigure()
        self.text = panes.Markdown("", css_classes=["rpam-lock-text"], margin=(0, 10))
        self.update()

    def update(self):
        """Place the current parameters (after every solve while the view exists)."""
        s = self.state
        pts = lock_points(s.current(), s.models)
        self.figure.update(pts)
        self.text.object = lock_text(pts)

    def panel(self):
        return pn.Column(panes.Markdown(INTRO, margin=(0, 10)),
                         panes.Figure(self.figure.fig, sizing_mode="stretch_width"), self.text,
                         sizing_mode="stretch_width")
