"""The curves thinned for display (views/thinning.py): a subset of the samples that keeps
every run's extremes, the ends and the gaps; the CSV keeps every sample."""

import numpy as np
import pytest

import rpam

pytest.importorskip("panel")
from rpam_explorer.views.thinning import COLUMNS, thin, thin_band, thin_index  # noqa: E402


def _runs(n, columns):
    edges = np.linspace(0, n, columns + 1).astype(int)
    return list(zip(edges[:-1], edges[1:]))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_runs_min_and_max_and_both_ends_are_kept(seed):
    rng = np.random.default_rng(seed)
    n = 2001
    x = np.cumsum(rng.uniform(0.1, 1.0, n))
    y = np.cumsum(rng.normal(size=n)) + 40 * (np.arange(n) == 777)  # a one-sample spike
    k = thin_index(x, y)
    assert k[0] == 0 and k[-1] == n - 1 and np.all(np.diff(k) > 0)
    assert k.size <= 4 * COLUMNS + 2 and k.size < n / 2
    assert 777 in k
    kept = set(k.tolist())
    for a, b in _runs(n, COLUMNS):
        assert a + int(np.argmin(y[a:b])) in kept and a + int(np.argmax(y[a:b])) in kept
    xs, ys = thin(x, y)
    assert np.array_equal(xs, x[k]) and np.array_equal(ys, y[k])  # samples, not new values
    assert ys.min() == y.min() and ys.max() == y.max()


def test_an_x_that_goes_back_keeps_its_turning_points():
    t = np.linspace(0, 20, 2001)
    x = 30 * np.sin(t)  # back and forth
    y = t
    k = thin_index(x, y)
    for a, b in _runs(t.size, COLUMNS):
        assert a + int(np.argmin(x[a:b])) in k and a + int(np.argmax(x[a:b])) in k


def test_gaps_stay_gaps_with_both_sides_kept():
    y = np.linspace(0, 1, 2001)
    y[500:700] = np.nan
    y[1500] = np.nan  # a gap of one sample
    k = thin_index(np.arange(y.size), y)
    for i in (499, 500, 699, 700, 1499, 1500, 1501):
        assert i in k
    ys = y[k]
    assert np.isnan(ys).sum() >= 3  # each gap still breaks the line


def test_a_short_curve_is_drawn_whole_and_lengths_must_match():
    x = np.arange(100.0)
    assert np.array_equal(thin_index(x, x ** 2), np.arange(100))
    xs, ys = thin(x, x ** 2)
    assert np.array_equal(xs, x) and np.array_equal(ys, x ** 2)
    with pytest.raises(ValueError, match="differ in length: 100 and 99"):
        thin_index(x, x[:-1])


def test_a_bands_edges_share_their_x():
    fr = rpam.solve("free-rotating", phi=35.0)
    x, lo, hi = thin_band(fr.theta_D, fr.theta_T_lower, fr.theta_T_upper)
    assert x.size == lo.size == hi.size < fr.theta_D.size
    assert set(thin_index(fr.theta_D, fr.theta_T_upper)) <= set(np.flatnonzero(np.isin(fr.theta_D, x)))
    assert not x.flags.writeable


def test_the_csv_has_every_sample_while_the_plot_draws_fewer():
    from rpam_explorer import Explorer

    ex = Explorer()
    want = rpam.solve("double-shearing", phi=35.0)
    drawn = np.asarray(ex.figures.src_theta["double-shearing"].data["ys"][0], dtype=float)
    assert drawn.size < want.theta_T.size
    assert ex.csv_text("double-shearing") == want.to_csv()
    assert np.array_equal(rpam.read_csv(ex.csv_text("double-shearing"))[1]["theta_T_deg"], want.theta_T)
