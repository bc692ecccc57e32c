"""The θ_T–θ_D and i plots' ranges (views/ranges.py): they hold what is drawn, stay still
while a slider moves, follow the data when it leaves them, and keep a user's zoom."""

import math

import numpy as np
import pytest

pytest.importorskip("panel")
from rpam_explorer.views import ranges  # noqa: E402
from rpam_explorer.views.ranges import extent, nice_range, sticky_range  # noqa: E402


@pytest.mark.parametrize("lo, hi", [(-315.0, 45.0), (0.0, 20.0), (-24.3, -1.2), (1e-3, 2e-3),
                                    (-1e5, 3.0), (7.0, 7.0), (0.0, 0.0)])
def test_a_nice_range_holds_the_padded_data_on_a_round_step(lo, hi):
    start, end = nice_range(lo, hi)
    span = hi - lo
    assert start <= lo - ranges.PAD * span * (1 - 1e-9) and end >= hi + ranges.PAD * span * (1 - 1e-9)
    assert end > start
    step = ranges._step(end - start if span == 0 else (hi - lo) * (1 + 2 * ranges.PAD))
    for v in (start, end):  # the ends are whole steps
        assert abs(v / step - round(v / step)) < 1e-9
    if span > 0:  # no more than two steps beyond the padded data, at each end
        assert start > lo - ranges.PAD * span - step - 1e-9 and end < hi + ranges.PAD * span + step + 1e-9


def test_the_rpam_field_theta_D_range_is_tight():
    # theta_D from 45 deg down 360 deg, padded 18 deg each side: rounded out to 20 deg
    assert nice_range(-315.0, 45.0) == (-340.0, 80.0)


def test_a_range_is_kept_while_the_data_fills_it_and_replaced_when_it_does_not():
    cur = nice_range(-100.0, 0.0)
    assert sticky_range(-98.0, -1.0, cur) == cur  # a small change: the same range
    assert sticky_range(-150.0, 0.0, cur) == nice_range(-150.0, 0.0)  # out of it
    assert sticky_range(-20.0, 0.0, cur) == nice_range(-20.0, 0.0)  # a fifth of it
    assert sticky_range(-98.0, -1.0, (None, None)) == nice_range(-98.0, -1.0)


def test_bad_bounds_are_refused_by_name():
    with pytest.raises(ValueError, match="nice_range"):
        nice_range(math.nan, 1.0)


def test_the_extent_skips_gaps_and_empty_curves():
    assert extent([np.array([1.0, np.nan, -3.0]), [], np.array([np.nan]), [7.5]]) == (-3.0, 7.5)
    assert extent([np.array([np.nan]), []]) is None


def _drawn(src):
    vals = src.data.get("ys") or []
    return [v for a in vals for v in np.asarray(a, float).ravel() if np.isfinite(v)]


def _ranges(f):
    return [(fig.x_range.start, fig.x_range.end, fig.y_range.start, fig.y_range.end)
            for fig in (f.theta, f.dev)]


def test_the_plots_ranges_hold_every_curve_drawn(ex):
    f = ex.curves.figures
    for fig, sources in ((f.theta, f.src_theta.values()), (f.dev, [*f.src_i.values(), f.src_bounds])):
        ys = [v for s in sources for v in _drawn(s)]
        xs = [v for s in sources for a in s.data.get("xs") or [] for v in np.asarray(a, float) if np.isfinite(v)]
        assert ys and xs
        assert fig.y_range.start <= min(ys) and max(ys) <= fig.y_range.end
        assert fig.x_range.start <= min(xs) and max(xs) <= fig.x_range.end
        assert (fig.x_range.reset_start, fig.x_range.reset_end) == (fig.x_range.start, fig.x_range.end)


def test_a_small_slider_step_sends_no_new_range(ex):
    f = ex.curves.figures
    before = _ranges(f)
    ex.state.h = ex.state.h + 0.05
    assert _ranges(f) == before


def test_the_ranges_follow_data_that_leaves_them(ex):
    f = ex.curves.figures
    ex.state.t_end = 60.0  # theta_D three times as far
    xs = [v for a in f.src_theta["revised-double-shearing"].data["xs"] for v in np.asarray(a, float)]
    assert f.theta.x_range.start <= min(xs) and max(xs) <= f.theta.x_range.end


def test_a_users_zoom_is_kept_and_reset_goes_to_the_new_data(ex):
    from bokeh.events import RangesUpdate, Reset

    f = ex.curves.figures
    f.theta._trigger_event(RangesUpdate(f.theta, x0=0, x1=1, y0=0, y1=1))
    shown = (f.theta.x_range.start, f.theta.x_range.end)
    ex.state.t_end = 60.0
    assert (f.theta.x_range.start, f.theta.x_range.end) == shown  # the view the user chose
    reset = (f.theta.x_range.reset_start, f.theta.x_range.reset_end)
    assert reset != shown  # what reset goes back to: the new data
    f.theta._trigger_event(Reset(f.theta))
    ex.state.t_end = 20.0
    assert (f.theta.x_range.start, f.theta.x_range.end) == (f.theta.x_range.reset_start, f.theta.x_range.reset_end)


def test_a_new_x_for_the_i_plot_gets_its_own_range(ex):
    from bokeh.events import RangesUpdate

    f = ex.curves.figures
    f.dev._trigger_event(RangesUpdate(f.dev, x0=0, x1=1, y0=0, y1=1))
    ex.state.x_axis = "theta_D"
    xs = [v for a in f.src_i["revised-double-shearing"].data["xs"] for v in np.asarray(a, float)]
    assert f.dev.x_range.start <= min(xs) and max(xs) <= f.dev.x_range.end
    assert f.dev.x_range.start < 0  # theta_D, not t
