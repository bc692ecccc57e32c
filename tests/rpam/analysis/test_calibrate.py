"""Calibration of h from (phi, averaged i), section 4.6 and Fig 6."""

import json
import math

import numpy as np
import pytest

import rpam
from rpam import ParameterError, calibrate_grid, calibrate_h, mean_deviation
from rpam._cli.main import main


@pytest.fixture(scope="module")
def c35():
    return calibrate_h(35.0, -25.0)


def test_calibrate_h_hits_the_target(c35):
    assert isinstance(c35, rpam.Calibration)
    assert c35.h == pytest.approx(1.9279, abs=2e-4)
    assert c35.i_at_h == pytest.approx(-25.0, abs=1e-5)
    # the computed h really gives -25 deg, and the interval's ends -26 and -24 deg
    m = mean_deviation(phi=35.0, h=[c35.h_low, c35.h, c35.h_high])
    assert m == pytest.approx([-26.0, -25.0, -24.0], abs=1e-4)
    assert c35.interval == (c35.h_low, c35.h_high)
    assert c35.h_low < c35.h < c35.h_high


def test_h_two_gives_the_papers_about_minus_25(c35):
    # section 4.4's h = 2 lies within a degree and a bit of -25: h(-25) is 1.93
    assert abs(c35.h - 2.0) < 0.1


def test_lock_threshold_reported(c35):
    # over the 120-720 deg window the response locks from h ~ 1.45 (the infinite-time
    # threshold is 1.492, docs/theory.md: a slower slip than the window is not seen)
    assert 1.40 < c35.h_lock < 1.49
    assert -56.0 < c35.i_lock < -45.0


@pytest.fixture(scope="module")
def grid():
    return calibrate_grid([20.0, 30.0, 40.0, 50.0], [-5.0, -15.0, -30.0])


def test_h_rises_with_phi_for_each_target(grid):
    # "for a given averaged i, the value of h increases with the increasing of phi"
    assert np.all(np.isfinite(grid.h))
    assert np.all(np.diff(grid.h, axis=0) > 0)


def test_i_magnitude_falls_as_h_rises(grid):
    # "for a given phi, the averaged i decreases [in magnitude] with the increasing of h"
    assert np.all(np.diff(grid.h, axis=1) < 0)  # targets -5, -15, -30: smaller h for larger |i|


def test_interval_widens_for_small_i(grid):
    # "the smaller is the i considered, the larger is the range of delta h"
    width = grid.h_high - grid.h_low
    assert np.all(np.diff(width, axis=1) < 0)


def test_h_proportional_to_sin_phi(grid):
    # eq (30) holds h and phi only as h / sin(phi): the "slightly non-linear" Fig 6 is h ~ sin(phi)
    ratio = grid.h / np.sin(np.radians(grid.phi))[:, None]
    assert np.ptp(ratio, axis=0) / ratio.mean(axis=0) == pytest.approx(0.0, abs=1e-5)


def test_grid_cell_as_calibration(grid):
    c = grid.calibration(1, 2)
    assert c.phi == 30.0 and c.i_target == -30.0 and c.h == grid.h[1, 2]


def test_no_h_for_positive_or_zero_i():
    with pytest.raises(ParameterError, match="i < 0"):
        calibrate_h(35.0, 0.5)
    with pytest.raises(ParameterError, match="i < 0"):
        calibrate_h(35.0, 0.0)


def test_no_h_below_the_locked_range():
    with pytest.raises(ParameterError, match="slips"):
        calibrate_h(35.0, -60.0)


def test_open_interval_near_zero():
    c = calibrate_h(35.0, -0.8, tol=1.0)
    assert math.isinf(c.h_high) and c.h_low < c.h
    assert mean_deviation(phi=35.0, h=c.h) == pytest.approx(-0.8, abs=1e-4)


def test_needs_a_wider_h_range():
    with pytest.raises(ParameterError, match="h_range"):
        calibrate_h(35.0, -5.0, h_range=(0.1, 3.0))


def test_bad_inputs():
    with pytest.raises(ParameterError, match="tol"):
        calibrate_h(35.0, -20.0, tol=0.0)
    with pytest.raises(ParameterError, match="phi"):
        calibrate_h(95.0, -20.0)


def test_unreachable_grid_cells_are_nan_with_reason():
    g = calibrate_grid([35.0], [-20.0, -70.0, 1.0])
    assert np.isfinite(g.h[0, 0]) and np.isnan(g.h[0, 1]) and np.isnan(g.h[0, 2])
    assert g.reason[0, 0] == "" and "slips" in g.reason[0, 1] and "i < 0" in g.reason[0, 2]
    with pytest.raises(ParameterError):
        g.calibration(0, 1)
    text = g.to_csv()
    assert sum(line.startswith("# unreachable: phi_deg=35.0 i_target_deg=") for line in text.splitlines()) == 2
    meta, cols = rpam.read_csv(text)
    assert cols["h"].shape == (3,) and np.ma.getmaskarray(cols["h"]).tolist() == [False, True, True]
    assert cols["h"][0] == pytest.approx(g.h[0, 0], rel=1e-15)


def test_other_field_settings_shift_h():
    # i is set mostly by a = b h / sin(phi) with b = A / omega (docs/theory.md): halving A
    # nearly doubles h (not exactly: the forcing b itself moves i a little)
    ratio = calibrate_h(35.0, -25.0, A=0.02 * math.pi).h / calibrate_h(35.0, -25.0).h
    assert 1.9 < ratio < 2.0


# --- the CLI -------------------------------------------------------------------------------
def test_cli_first_two_lines(capsys):
    assert main(["calibrate", "--phi", "35", "--i", "-25"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("h = ") and float(lines[0][4:]) == pytest.approx(1.9279, abs=2e-4)
    assert lines[1].startswith("interval = [") and lines[1].endswith("]")
    lo, hi = (float(x) for x in lines[1][len("interval = ["):-1].split(","))
    assert lo == pytest.approx(1.8770, abs=2e-4) and hi == pytest.approx(1.9841, abs=2e-4)


def test_cli_json(capsys):
    assert main(["calibrate", "--phi", "35", "--i", "-20", "--tol", "0.5", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["h"] == pytest.approx(calibrate_h(35.0, -20.0, tol=0.5).h, rel=1e-12)
    assert d["tol_deg"] == 0.5 and len(d["interval"]) == 2 and d["interval"][0] < d["h"] < d["interval"][1]


def test_cli_error_is_one_line(capsys):
    assert main(["calibrate", "--phi", "35", "--i", "5"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "i_target" in err


def test_agrees_with_the_dimensionless_reduction(c35):
    # rpam.h_for_mean_i solves the one-parameter equation du/dtau = 1 + a cos u - b cos tau
    # (docs/theory.md) independently of this grid-and-root search on eq (30)
    assert c35.h == pytest.approx(float(rpam.h_for_mean_i(-25.0, phi=35.0)), rel=1e-6)


# --- Fig 6's curves from the exact scaling h ~ sin(phi) of eq (30) -----------------------------
def test_fig6_curves_equal_a_direct_calibration_at_every_phi(grid):
    """One calibration per target at the reference phi, scaled by sin(phi): the same h as a
    calibration at each phi (the grid fixture: phi 20..50, i -5, -15, -30) to the
    calibration's own root tolerance."""
    c = rpam.fig6_curves([-5.0, -15.0, -30.0], phi=[20.0, 30.0, 40.0, 50.0])
    assert c.h.shape == (3, 4) and c.phi.tolist() == [20.0, 30.0, 40.0, 50.0]
    assert np.allclose(c.h, grid.h.T, rtol=2e-5)
    assert np.allclose(c.h_low, grid.h_low.T, rtol=2e-5) and np.allclose(c.h_high, grid.h_high.T, rtol=2e-5)
    assert np.allclose(c.h / np.sin(np.radians(c.phi)), c.h_over_sin_phi[:, None], rtol=1e-12)
    assert not c.h.flags.writeable and not c.phi.flags.writeable
    assert rpam.fig6_curves([-5.0, -15.0, -30.0], phi=[20.0, 30.0, 40.0, 50.0]) is c  # kept per process


def test_fig6_curves_default_is_the_papers_figure():
    c = rpam.fig6_curves()
    p = rpam.get_preset("fig6")
    assert c.i_target.tolist() == list(p["i_targets"])
    assert c.phi[0] == 20.0 and c.phi[-1] == 50.0
    assert c.settings["window"] == tuple(p["window_deg"]) and c.tol == p["tol_deg"]
    # REPRODUCTION.md: at phi = 35 deg, i = -25 deg needs h = 1.928 (calibrate_h's doctest)
    k = list(c.i_target).index(-25.0)
    assert float(np.interp(35.0, c.phi, c.h[k])) == pytest.approx(1.928, abs=2e-3)
    # each curve rises with phi; a larger |i| needs a smaller h
    assert np.all(np.diff(c.h, axis=1) > 0) and np.all(np.diff(c.h[:, 10]) < 0)


def test_fig6_curves_name_an_unreachable_target():
    c = rpam.fig6_curves([-20.0, -70.0], phi=[30.0, 40.0])
    assert np.all(np.isfinite(c.h[0])) and np.all(np.isnan(c.h[1]))
    assert c.reason[0] == "" and "slips" in c.reason[1] and "at phi = 30 deg" in c.reason[1]
    with pytest.raises(ParameterError):
        rpam.fig6_curves([5.0])
