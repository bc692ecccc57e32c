"""The two extra views: the lock map (rpam.default_lock_map, rpam.where) and the calibration of
h (rpam.calibrate_h). As for the main plots, every number comes from rpam; figures are built
once and updated in place.
"""

from __future__ import annotations

import numpy as np
from bokeh.models import ColorBar, ColumnDataSource, HoverTool, LinearColorMapper
from bokeh.palettes import Viridis256
from bokeh.plotting import figure

import rpam

from .plots import COLOURS

RATE_MODELS = ("double-shearing", "revised-double-shearing")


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
        self.src_points = ColumnDataSource({"a": [], "b": [], "color": [], "label": []},
                                           name="lockmap-points")
        pts = self.fig.scatter("a", "b", source=self.src_points, size=14, color="color",
                               line_color="white", line_width=2, legend_field="label")
        self.fig.add_tools(HoverTool(renderers=[pts], tooltips=[("", "@label")]))
        self.fig.legend.location = "top_left"

    def update(self, points):
        """``points``: the rpam.LockPoint of each rate model shown (or a message string)."""
        data = {"a": [], "b": [], "color": [], "label": []}
        for model, p in points.items():
            if isinstance(p, str):
                continue
            data["a"].append(p.a)
            data["b"].append(p.b)
            data["color"].append(COLOURS[model][0])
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


def calibration_text(c):
    """The result of rpam.calibrate_h, one paragraph."""
    lo, hi = c.window
    return (
        f"**h = {c.h:.5g}** gives ⟨i⟩ = {c.i_at_h:.4f}° over {lo:g}°–{hi:g}° of rotation "
        f"(φ = {c.phi:g}°, θ_T⁰ = {c.theta0:g}°); any h in [{c.h_low:.5g}, {c.h_high:.5g}] keeps "
        f"⟨i⟩ within {c.i_target:g} ± {c.tol:g}°. The response locks from h = {c.h_lock:.5g} "
        f"(⟨i⟩ = {c.i_lock:.4g}° there)."
    )
