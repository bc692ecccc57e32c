"""The calibration tab's Fig 6 chart: rpam.fig6_curves drawn as they are, and the session's
(φ, h) marked, following the sliders."""

import sys
from pathlib import Path

import numpy as np
import pytest

import rpam

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "app"))
pytest.importorskip("panel")
from rpam_explorer import Explorer  # noqa: E402


def test_the_fig6_chart_draws_rpams_curves_and_marks_the_session():
    ex = Explorer()
    ex.__panel__()
    ex._tabs.active = 3  # Calibrate h
    chart = ex.calibration.chart
    c = rpam.fig6_curves()
    assert len(chart.src.data["xs"]) == c.i_target.size == 6
    for k in range(c.i_target.size):
        assert np.array_equal(chart.src.data["xs"][k], c.phi) and np.array_equal(chart.src.data["ys"][k], c.h[k])
    assert chart.src.data["label"][4] == "⟨i⟩ = -25°"
    assert chart.now.data == {"x": [35.0], "y": [2.0]}
    ex.state.param.update(phi=27.5, h=1.25)
    assert chart.now.data == {"x": [27.5], "y": [1.25]}
    # every label has its unit
    assert "[°]" in chart.fig.xaxis[0].axis_label and "[-]" in chart.fig.yaxis[0].axis_label
