"""The volumetric strain plot: eps_v(t) of each dilatant model (rpam's Result.eps_v, eq 17a
integrated), built the first time a view has a dilatancy angle chi > 0, so that a session
that never sets chi pays nothing for it. Updated in place like the other figures."""

from __future__ import annotations

import numpy as np
from bokeh.models import ColumnDataSource, HoverTool, Legend, LegendItem, MultiLine
from bokeh.plotting import figure


from .plots import DASHES, MODEL_ORDER, NORMAL, curve_label, shades


class VolumeFigure:
    """ε_v against t for the models that carry it."""

    def __init__(self):
        self.fig = figure(title="Volumetric strain ε_v (eq 17a; dilation positive)", x_axis_label="t [s]",
                          y_axis_label="ε_v [-]", height=NORMAL["height"], sizing_mode="stretch_width",
                          tools="pan,wheel_zoom,box_zoom,reset,save", toolbar_location="above",
                          name="fig-eps-v", css_classes=["rpam-plot-eps-v"])
        self.fig.toolbar.logo = None
        self.fig.x_range.syncable = self.fig.y_range.syncable = False
        self.src = ColumnDataSource({"xs": [], "ys": [], "color": [], "dash": [], "label": []}, name="eps-v")
        r = self.fig.add_glyph(self.src, MultiLine(xs="xs", ys="ys", line_color="color", line_width=2,
                                                   line_dash="dash"))  # each model's (plots.DASHES)
        self.fig.add_tools(HoverTool(renderers=[r], tooltips=[("", "@label")]))
        self.legend = Legend(items=[LegendItem(label={"field": "label"}, renderers=[r])],
                             label_text_font_size=NORMAL["legend"], border_line_alpha=0)
        self.fig.add_layout(self.legend, "below")

    def update(self, view):
        """The eps_v curves of ``view`` (an rpam.Exploration); empty without chi."""
        data = {"xs": [], "ys": [], "color": [], "dash": [], "label": []}
        for m in MODEL_ORDER:
            batch = view.curves.get(m)
            if batch is None or batch[0].eps_v is None:
                continue
            for r, c in zip(batch, shades(m, len(batch))):
                data["xs"].append(np.asarray(r.t))
                data["ys"].append(np.ma.filled(np.ma.asarray(r.eps_v, dtype=float), np.nan))
                data["color"].append(c)
                data["dash"].append(DASHES[m])
                data["label"].append(f"{curve_label(view, m, r)}, χ = {r.params['chi']:g}°")
        self.src.data = data


def has_volume(view):
    """Whether a view carries eps_v (a chi was given and a dilatant model is shown)."""
    return bool(view.params.get("chi")) and any(
        b[0].eps_v is not None for b in view.curves.values())


__all__ = ["VolumeFigure", "has_volume"]
