"""Measured data, rpam.fit, rpam.compare and the `rpam fit` command (issue 16, parts 1-4).

Every data set is seeded; numbers are asserted, never wall-clock times.
"""

import json
import math
import os
import re
import subprocess
import sys

import numpy as np
import pytest

import rpam
from rpam import Measured, ParameterError, compare, fit, read_measured
from rpam._cli.main import main
from rpam._fitting.fit import _wrap
from rpam._fitting.measured import MAX_MEASURED_BYTES, MAX_MEASURED_ROWS

REVISED = "revised-double-shearing"


def noisy(model, sigma, seed, *, n=101, known=True, **kw):
    """A solve with Gaussian noise on theta_T, as Measured (sigma given or not)."""
    r = rpam.solve(model, n_points=n, **kw)
    y = np.asarray(r.theta_T) + np.random.default_rng(seed).normal(0.0, sigma, n)
    return Measured.from_arrays(r.t, theta_T=y, sigma=sigma if known else None)


@pytest.fixture(scope="module")
def clean():
    r = rpam.solve(REVISED, phi=35, h=2, n_points=201)
    return Measured.from_arrays(r.t, theta_T=np.asarray(r.theta_T))


# --- fitting: recovery, coverage, width -----------------------------------------------------
def test_noise_free_recovery_from_a_start_50_percent_off(clean):
    # the local fit alone from h = 3 (50 % high), and with the grid of starts from h = 1
    # (50 % low, on the slipping side of the lock threshold h ~ 1.49, a local minimum there)
    f = fit(clean, REVISED, start={"h": 3.0}, multistart=False, phi=35)
    assert abs(f.estimates["h"] - 2.0) < 1e-6 and f.converged
    assert f.rms < 1e-6
    f = fit(clean, REVISED, start={"h": 1.0}, phi=35)
    assert abs(f.estimates["h"] - 2.0) < 1e-6 and f.converged
    r = rpam.solve("double-shearing", phi=20, n_points=201)
    m = Measured.from_arrays(r.t, theta_T=np.asarray(r.theta_T))
    for start in (30.0, 10.0):
        f = fit(m, "double-shearing", ["phi"], start={"phi": start}, multistart=False)
        assert abs(f.estimates["phi"] - 20.0) < 1e-6


def test_two_free_parameters_and_theta0(clean):
    r = rpam.solve(REVISED, phi=35, h=2, theta0=30, n_points=201)
    m = Measured.from_arrays(r.t, theta_T=np.asarray(r.theta_T), sigma=0.5)
    f = fit(m, REVISED, ["h", "theta0"], start={"h": 3.0, "theta0": 45.0}, multistart=False, phi=35)
    assert f.estimates["h"] == pytest.approx(2.0, abs=1e-6)
    assert f.estimates["theta0"] == pytest.approx(30.0, abs=1e-6)
    assert all(iv.closed for iv in f.intervals.values())
    # the robust start finds theta0 from the data's first point
    f2 = fit(m, REVISED, ["h", "theta0"], phi=35)
    assert f2.estimates["theta0"] == pytest.approx(30.0, abs=1e-6)


def test_coverage_of_the_95_percent_profile_interval():
    # 100 seeded data sets, sigma = 1 deg given per point, true h = 2 (phi = 35 deg, 101
    # points over 20 s), the default errors="auto". Measured: 92 of 100 intervals hold h = 2
    # (sigma estimated instead: 91 of 100); the lag-1 autocorrelation of the residuals is
    # significant in 4 of the 100 (the 5 % test's false alarms), which are fitted with AR(1)
    # errors; the other 96 are the white-noise fit itself.
    r = rpam.solve(REVISED, phi=35, h=2, n_points=101)
    th = np.asarray(r.theta_T)
    inside = ar1 = 0
    for seed in range(100):
        y = th + np.random.default_rng(seed).normal(0.0, 1.0, th.size)
        f = fit(Measured.from_arrays(r.t, theta_T=y, sigma=1.0), REVISED, phi=35)
        assert f.converged, f.message
        iv = f.intervals["h"]
        assert iv.closed and iv.low < f.estimates["h"] < iv.high
        inside += iv.low <= 2.0 <= iv.high
        ar1 += f.errors == "ar1"
        assert (f.warning != "") == (f.errors == "ar1")
    assert 90 <= inside <= 98
    assert ar1 <= 10


def ar1_noise(n, rho, sd, seed):
    """An AR(1) series e_k = rho e_(k-1) + u_k, u ~ N(0, sd), started stationary (sd / sqrt(1 - rho^2))."""
    u = np.random.default_rng(seed).normal(0.0, sd, n)
    e = np.empty(n)
    e[0] = u[0] / math.sqrt(1.0 - rho * rho)
    for k in range(1, n):
        e[k] = rho * e[k - 1] + u[k]
    return e


def test_coverage_with_ar1_noise():
    # issue 34, item 6: rpam's revised model (h = 2, phi = 35 deg, 2001 points over 20 s) with
    # AR(1) noise of rho = 0.9 and innovations of 1 deg (sigma estimated). Measured: the default
    # (auto -> AR(1) in every record) holds h = 2 in 92 of 100, median width 0.057; the
    # white-noise interval on the same records in 37 of 100, median width 0.0128 (issue 34:
    # 10 of 40, median width 0.012). benchmarks/fit.py --coverage runs more records.
    r = rpam.solve(REVISED, phi=35, h=2)
    th = np.asarray(r.theta_T)
    inside = inside_white = 0
    widths, widths_white, rhos = [], [], []
    for seed in range(100):
        m = Measured.from_arrays(r.t, theta_T=th + ar1_noise(th.size, 0.9, 1.0, seed))
        f = fit(m, REVISED, phi=35)
        assert f.errors == "ar1" and f.converged and "AR(1)" in f.warning, f.message
        iv = f.intervals["h"]
        inside += iv.low <= 2.0 <= iv.high
        widths.append(iv.width)
        rhos.append(f.rho)
        w = fit(m, REVISED, phi=35, errors="white")
        assert "too narrow" in w.warning
        inside_white += w.intervals["h"].low <= 2.0 <= w.intervals["h"].high
        widths_white.append(w.intervals["h"].width)
    assert 90 <= inside <= 98
    assert inside_white <= 50
    assert np.median(widths) > 3.5 * np.median(widths_white)
    assert np.median(rhos) == pytest.approx(0.9, abs=0.01)


def test_ar1_result_reports_rho_and_the_effective_sample_size(tmp_path):
    r = rpam.solve(REVISED, phi=35, h=2, n_points=501)
    m = Measured.from_arrays(r.t, theta_T=np.asarray(r.theta_T) + ar1_noise(501, 0.8, 1.0, 3))
    f = fit(m, REVISED, phi=35)
    assert f.errors == "ar1" and f.rho == pytest.approx(0.8, abs=0.05)
    assert f.autocorrelation == pytest.approx(f.rho, abs=0.02)
    assert f.n_effective == pytest.approx(501 * (1 - f.rho) / (1 + f.rho))
    assert f.k == 3  # h, sigma, rho
    # rho is the maximum-likelihood one: held a little off it, the likelihood is lower
    for d in (-0.02, 0.02):
        assert fit(m, REVISED, phi=35, rho=f.rho + d).log_likelihood < f.log_likelihood
    held = fit(m, REVISED, phi=35, rho=f.rho)
    assert held.k == 2 and held.log_likelihood == pytest.approx(f.log_likelihood, abs=1e-6)
    assert held.estimates["h"] == pytest.approx(f.estimates["h"], rel=1e-6)
    # the profile's ends: the likelihood ratio with rho and sigma maximised out is 3.84 there
    x, s = f.profiles["h"]
    for end in (f.intervals["h"].low, f.intervals["h"].high):
        assert s[int(np.argmin(np.abs(x - end)))] == pytest.approx(3.8415, abs=1e-3)
    lines = f.summary().splitlines()
    assert re.fullmatch(r"h = \d\.\d+", lines[0]) and lines[1].startswith("interval = [")
    res = next(ln for ln in lines if ln.startswith("residuals = "))
    assert f"effective sample size {f.n_effective:.0f} of 501" in res and f"rho = {f.rho:.3f}" in res
    warn = [ln for ln in lines if ln.startswith("warning = ")]
    assert len(warn) == 1 and "AR(1)" in warn[0] and "lag-1 autocorrelation 0.8" in warn[0]
    d = json.loads(f.to_json())
    assert d["errors"] == "ar1" and d["rho"] == f.rho and d["n_effective"] == f.n_effective
    assert "# errors: ar1" in f.to_csv()
    # with sigma given per point the same model: rho found, the interval wider than white noise's
    mk = Measured.from_arrays(r.t, theta_T=m.values, sigma=1.0 / math.sqrt(1 - 0.64))
    fk, wk = fit(mk, REVISED, phi=35), fit(mk, REVISED, phi=35, errors="white")
    assert fk.errors == "ar1" and fk.rho == pytest.approx(f.rho, abs=0.02)
    assert fk.intervals["h"].width > 2 * wk.intervals["h"].width and "too narrow" in wk.warning
    assert "delta(-2 log L)" in fk.statistic


def test_auto_keeps_the_white_noise_fit_bit_for_bit_when_the_residuals_are_not_correlated():
    m = noisy(REVISED, 1.0, 7, n=201, phi=35, h=2)
    a, w = fit(m, REVISED, phi=35), fit(m, REVISED, phi=35, errors="white")
    assert a.errors == w.errors == "white" and a.autocorrelation < 1.645 / math.sqrt(201)
    assert a.warning == "" and math.isnan(a.rho) and a.n_effective <= 201
    assert a.to_json() == w.to_json() and np.array_equal(a.residuals, w.residuals)
    # forced AR(1) on white noise: rho near 0 and nearly the same interval
    f = fit(m, REVISED, phi=35, errors="ar1")
    assert abs(f.rho) < 0.15 and f.intervals["h"].width == pytest.approx(w.intervals["h"].width, rel=0.2)
    # a noise-free record: the residuals are the integrator's round-off, correlated or not
    truth = rpam.solve(REVISED, phi=35, h=1.7, t_end=10.0, n_points=41)
    f = fit(read_measured(truth.to_csv()), REVISED, free=("h", "phi"), intervals=False)
    assert f.errors == "white" and f.rms < 1e-9 and f.warning == ""


def test_ar1_at_uneven_spacing_and_bad_arguments():
    # an Ornstein-Uhlenbeck noise sampled unevenly: rho per median spacing, rho ** (dt / median dt)
    r = rpam.solve(REVISED, phi=35, h=2, n_points=2001)
    g = np.random.default_rng(4)
    idx = np.unique(np.r_[0, np.sort(g.choice(np.arange(1, 2001), 700, replace=False))])
    dt = np.diff(r.t[idx])
    e = np.empty(idx.size)
    e[0] = g.normal()
    for k in range(1, idx.size):
        c = 0.99 ** (dt[k - 1] / 0.01)
        e[k] = c * e[k - 1] + math.sqrt(1 - c * c) * g.normal()
    m = Measured.from_arrays(r.t[idx], theta_T=np.asarray(r.theta_T)[idx] + e)
    f = fit(m, REVISED, phi=35, errors="ar1")
    assert f.rho == pytest.approx(0.99 ** (np.median(dt) / 0.01), abs=0.03)
    assert f.intervals["h"].low <= 2.0 <= f.intervals["h"].high
    clean = noisy(REVISED, 1.0, 1, phi=35, h=2)
    for call, name in ((lambda: fit(clean, REVISED, errors="red"), "errors"),
                       (lambda: fit(clean, REVISED, rho=1.5), "rho"),
                       (lambda: fit(clean, REVISED, rho=0.5, errors="white"), "errors"),
                       (lambda: compare(clean, errors="AR1"), "errors")):
        with pytest.raises(ParameterError) as exc:
            call()
        assert exc.value.name == name and "\n" not in str(exc.value)


def test_interval_width_shrinks_like_one_over_sqrt_n():
    def width(n, seed=None):
        r = rpam.solve(REVISED, phi=35, h=2, n_points=n)
        y = np.asarray(r.theta_T)
        if seed is not None:
            y = y + np.random.default_rng(seed).normal(0.0, 1.0, n)
        f = fit(Measured.from_arrays(r.t, theta_T=y, sigma=1.0), REVISED, phi=35)
        return f.intervals["h"].width, f.stderr["h"]

    # noise-free data with sigma given: the expected width, 4 x the points -> half the width
    (w1, s1), (w4, s4) = width(101), width(401)
    assert w1 / w4 == pytest.approx(2.0, rel=0.02)
    assert s1 / s4 == pytest.approx(2.0, rel=0.02)
    assert w1 == pytest.approx(2 * 1.96 * s1, rel=0.02)  # nearly linear here: profile = Wald
    # and on seeded noisy data, on average over 10 seeds
    r = np.mean([width(101, s)[0] for s in range(10)]) / np.mean([width(401, s)[0] for s in range(10)])
    assert r == pytest.approx(2.0, rel=0.1)


def test_sigma_estimated_gives_the_likelihood_ratio_form():
    m = noisy(REVISED, 1.0, 5, known=False, phi=35, h=2)
    f = fit(m, REVISED, phi=35)
    assert not f.sigma_known and f.chi2 is None
    assert f.sigma == pytest.approx(1.0, abs=0.2)
    assert "n ln(S/S_min)" in f.statistic
    # at each end, n ln(S/S_min) = 3.84
    x, s = f.profiles["h"]
    for end in (f.intervals["h"].low, f.intervals["h"].high):
        k = int(np.argmin(np.abs(x - end)))
        assert s[k] == pytest.approx(3.8415, abs=1e-3)
    assert f.k == 2  # h and sigma
    assert f.aic == pytest.approx(-2 * f.log_likelihood + 4)
    assert f.bic == pytest.approx(-2 * f.log_likelihood + 2 * math.log(f.n))


# --- the modulo-180 residual ------------------------------------------------------------------
def test_data_crossing_plus_minus_90_fits_as_well_as_data_that_does_not():
    # locked (h = 2): theta_T turns from 45 to -300 deg; the same data wrapped to (-90, 90]
    # gives the same fit to round-off
    r = rpam.solve(REVISED, phi=35, h=2, n_points=201)
    y = np.asarray(r.theta_T) + np.random.default_rng(3).normal(0, 1, 201)
    cont = fit(Measured.from_arrays(r.t, theta_T=y, sigma=1.0), REVISED, phi=35)
    wrapped = fit(Measured.from_arrays(r.t, theta_T=_wrap(y), sigma=1.0), REVISED, phi=35)
    assert np.abs(y).max() > 200 and np.abs(_wrap(y)).max() <= 90
    assert wrapped.estimates["h"] == pytest.approx(cont.estimates["h"], abs=1e-9)
    assert wrapped.rms == pytest.approx(cont.rms, abs=1e-9)
    assert np.allclose(wrapped.residuals, cont.residuals, atol=1e-9)
    # slipping (h = 1): i = theta_D - theta_T turns through whole half-turns; its wrapped
    # series fits to the noise level, as the locked one does
    r = rpam.solve(REVISED, phi=35, h=1, n_points=201)
    i = np.asarray(r.i) + np.random.default_rng(3).normal(0, 1, 201)
    assert np.ptp(np.asarray(r.i)) > 180
    slip = fit(Measured.from_arrays(r.t, i=_wrap(i), sigma=1.0), REVISED, phi=35)
    assert slip.data.kind == "i"
    assert slip.intervals["h"].low <= 1.0 <= slip.intervals["h"].high
    assert slip.rms == pytest.approx(cont.rms, rel=0.05)
    assert np.all(slip.residuals > -90) and np.all(slip.residuals <= 90)


def test_wrap_is_minus_90_exclusive_90_inclusive():
    assert _wrap(np.array([90.0, -90.0, 270.0, 180.0, -179.0]))[[0, 1, 2, 3]].tolist() == [90.0, 90.0, 90.0, 0.0]
    assert _wrap(np.array([-179.0]))[0] == pytest.approx(1.0)


# --- identifiability ---------------------------------------------------------------------------
def test_deep_lock_with_large_noise_gives_an_open_interval():
    # h = 50 at phi = 35: deep in the locked range, i barely depends on h; sigma = 10 deg
    f = fit(noisy(REVISED, 10.0, 0, n=51, phi=35, h=50), REVISED, phi=35)
    iv = f.intervals["h"]
    assert iv.high == math.inf and iv.high_label == "open" and not iv.closed
    assert "upper open" in iv.label and "inf)" in iv.text()
    assert f.interval_text("h").endswith("(upper open)")
    assert iv.low < 50


def test_parameters_that_enter_through_one_coefficient_are_flagged(clean):
    f = fit(clean, REVISED, ["h", "phi"], theta0=45)
    assert "not separately identifiable" in f.message
    assert math.isinf(f.stderr["h"]) and math.isinf(f.stderr["phi"])
    assert f.intervals["phi"].high_label == "clipped"  # phi up to its bound 90 fits as well
    assert f.rms < 1e-6


def test_estimate_at_a_bound_is_clipped_and_said():
    m = noisy(REVISED, 1.0, 2, phi=35, h=2)
    f = fit(m, "cosserat", ["phi"])
    assert f.estimates["phi"] == 0.0
    assert f.intervals["phi"].low_label == "clipped" and "at its bound" in f.message


# --- comparing models ------------------------------------------------------------------------
def test_each_model_is_ranked_first_on_its_own_data():
    # sigma = 5 deg (estimated), 101 points: double-shearing phi = 20 deg (locked) and
    # revised h = 2 (phi = 35 deg). Measured: 100 of 100 seeds each.
    for model, kw in (("double-shearing", {"phi": 20}), (REVISED, {"phi": 35, "h": 2})):
        r = rpam.solve(model, n_points=101, **kw)
        assert rpam.classify(r).state == "locked"
        th = np.asarray(r.theta_T)
        first = 0
        for seed in range(100):
            y = th + np.random.default_rng(seed).normal(0.0, 5.0, th.size)
            c = compare(Measured.from_arrays(r.t, theta_T=y), phi=kw["phi"])
            first += c.best.model == model
        assert first == 100, model
        assert first >= 95


def test_comparison_table_and_the_coaxial_baseline():
    c = compare(noisy(REVISED, 2.0, 1, phi=35, h=2), phi=35)
    assert set(c.models) == {"coaxial", "double-shearing", REVISED, "cosserat"}
    assert c.best.model == REVISED and c.beats_baseline(REVISED) is True
    assert c.beats_baseline("coaxial") is None
    assert sum(c.weights) == pytest.approx(1.0) and c.delta_aic[0] == 0.0
    assert list(c.delta_aic) == sorted(c.delta_aic)
    rows = c.rows()
    assert [r["rank"] for r in rows] == [1, 2, 3, 4]
    text = c.summary()
    assert text.splitlines()[0].split()[:2] == ["rank", "model"]
    assert "baseline" in text and "beats it" in text
    # the baseline is added when not asked for, and a mapping chooses what each model fits
    c2 = compare(c.best.data, models=[REVISED], free={REVISED: ("h", "theta0")}, phi=35)
    assert c2.models[0] == REVISED and "coaxial" in c2.models
    assert c2[REVISED].free == ("h", "theta0")
    assert json.loads(c2.to_json())["ranking"][0]["model"] == REVISED
    assert c2.to_csv().splitlines()[1].startswith("rank,model")


def test_compare_ranks_every_model_with_one_ar1_error_model():
    r = rpam.solve(REVISED, phi=35, h=2, n_points=501)
    m = Measured.from_arrays(r.t, theta_T=np.asarray(r.theta_T) + ar1_noise(501, 0.9, 1.0, 2))
    c = compare(m, phi=35)
    assert c.errors == "ar1" and c.rho_model == REVISED and c.best.model == REVISED
    assert all(f.errors == "ar1" and f.rho == c.rho for f in c.fits)  # one rho for all
    assert c.rho == pytest.approx(fit(m, REVISED, phi=35, errors="ar1").rho, abs=1e-6)
    assert "every model is fitted and ranked with the AR(1)" in c.warning
    text = c.summary()
    assert f"errors = AR(1) with rho = {c.rho:.3f} for every model" in text and "warning = " in text
    d = json.loads(c.to_json())
    assert d["errors"] == "ar1" and d["ranking"][0]["rho"] == c.rho
    assert c.to_csv().splitlines()[1].endswith(",errors,rho,autocorrelation,n_effective")
    # forced white: the white ranking, its warning naming the fix
    w = compare(m, phi=35, errors="white")
    assert w.errors == "white" and "too narrow" in w.warning and math.isnan(w.rho)
    # white records: the white-noise ranking, no warning
    c0 = compare(noisy(REVISED, 2.0, 1, phi=35, h=2), phi=35)
    assert c0.errors == "white" and c0.warning == "" and "errors = white noise" in c0.summary()


# --- the result object --------------------------------------------------------------------
def test_fit_result_carries_what_a_view_shows(tmp_path):
    m = noisy(REVISED, 1.0, 7, phi=35, h=2)
    f = fit(m, REVISED, phi=35)
    assert isinstance(f, rpam.FitResult) and isinstance(f.intervals["h"], rpam.Interval)
    assert isinstance(f.result, rpam.Result) and f.result.params["h"] == f.estimates["h"]
    assert np.array_equal(f.result.t, m.t)  # a solve's grid: the best fit at the data's times
    assert np.allclose(np.asarray(f.result.theta_T), f.fitted, atol=1e-9)
    assert f.n == 101 and f.k == 1 and f.sigma_known
    assert f.rms == pytest.approx(np.sqrt(np.mean(f.residuals ** 2)))
    assert f.solve_kwargs()["h"] == f.estimates["h"] and f.solve_kwargs()["flow"] == "rpam"
    with pytest.raises(AttributeError):
        f.model = "coaxial"
    with pytest.raises(TypeError):
        f.estimates["h"] = 1.0
    with pytest.raises(ValueError):
        f.residuals[0] = 0.0
    lines = str(f).splitlines()
    assert re.fullmatch(r"h = \d\.\d+", lines[0]) and re.fullmatch(r"interval = \[\d\.\d+, \d\.\d+\]", lines[1])
    d = json.loads(f.to_json())
    assert d["estimates"]["h"] == f.estimates["h"] and d["intervals"]["h"]["label"] == "closed"
    # the CSV of data and fit reads back as measured data and fits again to the same h
    text = f.to_csv(tmp_path / "fit.csv")
    assert (tmp_path / "fit.csv").read_text() == text and os.listdir(tmp_path) == ["fit.csv"]
    assert "theta_T_fit_deg" in text and "# estimate_h: " in text
    again = fit(read_measured(text), REVISED)
    assert again.estimates["h"] == pytest.approx(f.estimates["h"], abs=1e-9)


def test_without_intervals_and_coaxial_nothing_to_fit(clean):
    f = fit(clean, REVISED, intervals=False, phi=35)
    assert f.intervals["h"].label == "not computed" and f.interval_text("h") == "interval = not computed"
    c = fit(clean, "coaxial", ())
    assert c.free == () and c.estimates == {} and "nothing to fit" in c.message


def test_fit_refuses_bad_arguments_with_one_line(clean):
    cases = [
        (lambda: fit(clean, "free-rotating", ["phi"]), "model"),
        (lambda: fit(clean, "double-shearing", ["h"]), "free"),
        (lambda: fit(clean, REVISED, ["h", "h"]), "free"),
        (lambda: fit(clean, REVISED, ["h"], h=2), "h"),
        (lambda: fit(clean, REVISED, ["phi"]), "h"),  # h fixed but given nowhere
        (lambda: fit(clean, REVISED, level=1.5), "level"),
        (lambda: fit(clean, REVISED, start={"phi": 3}), "start"),
        (lambda: fit(clean, REVISED, start={"h": -1}), "h"),
        (lambda: fit(clean, REVISED, phi=120), "phi"),
        (lambda: fit(clean, REVISED, bogus=1), "bogus"),
        (lambda: fit(clean, REVISED, flow="simple-shear"), "gamma_dot"),
    ]
    for call, name in cases:
        with pytest.raises(ParameterError) as e:
            call()
        assert e.value.name == name and "\n" not in str(e.value)


# --- reading measured data ---------------------------------------------------------------------
def noisy_csv(r, seed, sigma=1.0, noise=None):
    """``r.to_csv()`` (metadata and all) with N(0, sigma) deg noise (or ``noise``) added to theta_T_deg."""
    if noise is None:
        noise = np.random.default_rng(seed).normal(0, sigma, r.t.size)
    y = np.asarray(r.theta_T) + noise
    head, body = r.to_csv().split("\nt_s,", 1)
    rows = body.splitlines()
    j = ("t_s," + rows[0]).split(",").index("theta_T_deg")
    out = []
    for k, row in enumerate(rows[1:]):
        f = row.split(",")
        f[j] = repr(float(y[k]))
        out.append(",".join(f))
    return head + "\nt_s," + rows[0] + "\n" + "\n".join(out) + "\n"


def test_rpam_solve_output_with_noise_fits_back(tmp_path):
    r = rpam.solve(REVISED, phi=35, h=2, A=0.1, n_points=201)
    noisy_text = noisy_csv(r, 11)
    m = read_measured(noisy_text)
    assert m.loading["flow"] == "rpam" and m.loading["A"] == 0.1 and m.settings["phi"] == 35.0
    assert m.n == 201 and m.kind == "theta_T" and m.sigma is None
    f = fit(m, REVISED)  # phi and theta0 from the metadata
    assert f.fixed["phi"] == 35.0 and f.intervals["h"].low <= 2.0 <= f.intervals["h"].high
    # keywords override the metadata: the wrong A no longer fits
    bad = fit(read_measured(noisy_text, A=0.2), REVISED)
    assert bad.rms > 3 * f.rms
    # bytes (an upload) and a file read the same
    p = tmp_path / "run.csv"
    p.write_text(noisy_text)
    assert np.array_equal(read_measured(p).values, m.values)
    assert np.array_equal(read_measured(noisy_text.encode(), name="up.csv").values, m.values)
    assert read_measured(noisy_text.encode(), name="up.csv").source == "up.csv"
    assert read_measured(noisy_text, column="i").kind == "i"


def test_other_flows_from_metadata_and_sigma_column():
    r = rpam.solve("double-shearing", phi=30, flow="simple-shear", gamma_dot=0.5, n_points=51, t_end=5)
    lines = ["# flow: simple-shear", "# gamma_dot_per_s: 0.5", "t_s,theta_T_deg,sigma_deg"]
    lines += [f"{float(t)!r},{float(th)!r},0.5" for t, th in zip(r.t, np.asarray(r.theta_T))]
    m = read_measured("\n".join(lines) + "\n")
    assert m.loading["flow"] == "simple-shear" and m.loading["gamma_dot"] == 0.5
    assert np.all(m.sigma == 0.5)
    f = fit(m, "double-shearing", ["phi"])
    assert f.estimates["phi"] == pytest.approx(30.0, abs=1e-6) and f.sigma_known


def test_data_may_start_after_zero_and_be_unevenly_spaced():
    r = rpam.solve(REVISED, phi=35, h=2, n_points=2001)
    idx = np.unique(np.r_[np.arange(50, 2001, 37), 2000])
    m = Measured.from_arrays(r.t[idx], theta_T=np.asarray(r.theta_T)[idx])
    f = fit(m, REVISED, start={"h": 3.0}, phi=35)
    assert f.estimates["h"] == pytest.approx(2.0, abs=1e-6)
    assert f.result.t.size == 2001  # not a solve's grid: the best fit on the default grid


@pytest.mark.parametrize("text,detail", [
    ("", "it is empty"),
    ("# only a comment\n\n", "no header line"),
    ("t_s,x\n0,1\n", "a column theta_T_deg or i_deg"),
    ("time,theta_T_deg\n0,1\n", "a column t_s"),
    ("t_s,theta_T_deg\n0,45\n1,hello\n", "row 2 (line 3): theta_T_deg = 'hello' is not a number"),
    ("t_s,theta_T_deg\n0,45\n1,nan\n", "row 2 (line 3): theta_T_deg = nan"),
    ("t_s,theta_T_deg\n0,45\n1,inf\n", "finite numbers"),
    ("t_s,theta_T_deg\n0,45\n2,40\n1,30\n", "row 3 (line 4): t_s = 1.0 after 2.0"),
    ("t_s,theta_T_deg\n0,45\n0,40\n", "strictly increasing"),
    ("t_s,theta_T_deg\n-1,45\n0,40\n", "row 1 (line 2): t_s = -1.0"),
    ("t_s,theta_T_deg\n0,45\n", "at least 2 rows"),
    ("t_s,theta_T_deg\n0,45\n1,40,3\n", "row 2 (line 3) has 3"),
    ("t_s,theta_T_deg\n0,45\n1,\n", "row 2 (line 3): theta_T_deg is empty"),
    ("t_s,theta_T_deg,sigma_deg\n0,45,1\n1,40,-1\n", "row 2 (line 3): sigma_deg = -1.0"),
    ("t_s,theta_T_deg,t_s\n0,45,0\n", "'t_s' appears twice"),
    ("t_s,theta_T_deg\n0,45\n1,1e300\n", "|theta_T_deg| <= 1e+06"),
    ("# A_per_s: fast\nt_s,theta_T_deg\n0,45\n1,40\n", "metadata line A_per_s"),
    ("This is not a CSV at all, just some prose.\nAnd a second line.\n", "a column t_s"),
])
def test_bad_files_give_one_clear_line(text, detail):
    with pytest.raises(ParameterError) as e:
        read_measured(text)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith("data = '<text>' is not allowed: ") and detail in msg, msg


def test_binary_huge_and_missing_files(tmp_path):
    for data, detail in ((b"t_s,theta_T_deg\n0,1\x00\n", "line 2 holds a NUL byte"),
                         (b"\xff\xfe\x00garbage", "NUL byte"),
                         (b"t_s,theta_T_deg\n0,\xe9\n", "not UTF-8")):
        with pytest.raises(ParameterError, match=re.escape(detail)):
            read_measured(data, name="up.bin")
    # a million rows of garbage: refused at the first row (the header has no t_s) ...
    garbage = "garbage,more\n" * 1_000_000
    with pytest.raises(ParameterError, match="a column t_s"):
        read_measured(garbage)
    # ... or, numbers past the row cap, at the first row beyond it, and bytes past the size cap
    rows = "t_s,theta_T_deg\n" + "".join(f"{k},0\n" for k in range(MAX_MEASURED_ROWS + 1))
    with pytest.raises(ParameterError, match=f"at most {MAX_MEASURED_ROWS} rows.*row {MAX_MEASURED_ROWS + 1}"):
        read_measured(rows)
    big = tmp_path / "big.csv"
    with open(big, "wb") as fh:
        fh.truncate(MAX_MEASURED_BYTES + 1)
    with pytest.raises(ParameterError, match="at most 20 MB"):
        read_measured(big)
    with pytest.raises(ParameterError, match="no such file"):
        read_measured(tmp_path / "none.csv")
    with pytest.raises(ParameterError, match="not a directory"):
        read_measured(tmp_path)
    with pytest.raises(ParameterError, match="column"):
        read_measured("t_s,theta_T_deg\n0,1\n1,2\n", column="phi")
    with pytest.raises(ParameterError) as e:
        Measured.from_arrays([0, 1, 1], theta_T=[1, 2, 3])
    assert "index 2: t_s = 1.0 after 1.0" in str(e.value)


# --- the command line --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def run_csv(tmp_path_factory):
    """An `rpam solve` output (phi = 35, h = 2, 201 points) with sigma = 1 deg noise added."""
    p = tmp_path_factory.mktemp("fit") / "run.csv"
    p.write_text(noisy_csv(rpam.solve(REVISED, phi=35, h=2, n_points=201), 0))
    return p


def test_cli_prints_estimate_and_interval_first(run_csv, capsys):
    assert main(["fit", str(run_csv), "--model", REVISED, "--free", "h"]) == 0
    lines = capsys.readouterr().out.splitlines()
    m1 = re.fullmatch(r"h = (\d+\.\d+)", lines[0])
    m2 = re.fullmatch(r"interval = \[(\d+\.\d+), (\d+\.\d+)\]", lines[1])
    assert m1 and m2, lines[:2]
    lo, hi = float(m2.group(1)), float(m2.group(2))
    assert lo < float(m1.group(1)) < hi and lo <= 2.0 <= hi
    assert any(ln.startswith("rms = ") for ln in lines) and any(ln.startswith("aic = ") for ln in lines)
    assert any(ln.startswith("converged = yes") for ln in lines)


def test_cli_two_free_json_output_and_png(run_csv, tmp_path, capsys):
    out, png = tmp_path / "fit.csv", tmp_path / "fit.png"
    args = ["fit", str(run_csv), "--model", REVISED, "--free", "h", "--free", "theta0", "--json", "-o", str(out)]
    assert main(args) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["free"] == ["h", "theta0"] and d["intervals"]["theta0"]["label"] == "closed"
    assert read_measured(out).n == 201 and "# estimate_theta0: " in out.read_text()
    assert sorted(os.listdir(tmp_path)) == ["fit.csv"]
    pytest.importorskip("matplotlib")
    assert main(["fit", str(run_csv), "--model", REVISED, "--start", "h=3", "--png", str(png)]) == 0
    capsys.readouterr()
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(os.listdir(tmp_path)) == ["fit.csv", "fit.png"]


def test_cli_errors_flag_prints_rho_the_effective_sample_size_and_the_warning(tmp_path, capsys):
    r = rpam.solve(REVISED, phi=35, h=2, n_points=501)
    p = tmp_path / "ar1.csv"
    p.write_text(noisy_csv(r, None, noise=ar1_noise(501, 0.9, 1.0, 5)))
    assert main(["fit", str(p), "--model", REVISED]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("h = ") and lines[1].startswith("interval = [")
    res = next(ln for ln in lines if ln.startswith("residuals = "))
    assert re.search(r"lag-1 autocorrelation 0\.[89]\d+, effective sample size \d+ of 501; errors = AR\(1\), "
                     r"rho = 0\.[89]\d\d", res), res
    assert any(ln.startswith("warning = residuals correlated") for ln in lines)
    assert main(["fit", str(p), "--model", REVISED, "--errors", "white"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert any(ln.startswith("warning = ") and "--errors ar1" in ln for ln in lines)
    assert any(ln.endswith("errors = white noise") for ln in lines)
    assert main(["fit", str(p), "--compare"]) == 0
    text = capsys.readouterr().out
    assert text.splitlines()[1].split()[:2] == ["1", REVISED] and "errors = AR(1) with rho = " in text
    assert main(["fit", str(p), "--compare", "--errors", "white", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["errors"] == "white"
    try:
        code = main(["fit", str(p), "--model", REVISED, "--errors", "red"])
    except SystemExit as exc:
        code = exc.code
    assert code == 2 and "invalid choice" in capsys.readouterr().err


def test_cli_compare_prints_the_ranking(run_csv, tmp_path, capsys):
    assert main(["fit", str(run_csv), "--compare", "-o", str(tmp_path / "rank.csv")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[:2] == ["rank", "model"] and lines[1].split()[:2] == ["1", REVISED]
    assert "beats it" in lines[1] and any("baseline" in ln for ln in lines[2:5])
    assert (tmp_path / "rank.csv").read_text().splitlines()[2].split(",")[1] == REVISED
    assert main(["fit", str(run_csv), "--compare", "--models", "double-shearing", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert {r["model"] for r in d["ranking"]} == {"coaxial", "double-shearing"}


@pytest.mark.parametrize("args,name", [
    (["{missing}", "--model", REVISED], "no such file"),
    (["{run}"], "model = None"),
    (["{run}", "--model", "double-shearing", "--free", "h"], "free = 'h'"),
    (["{run}", "--model", REVISED, "--start", "h"], "start = 'h'"),
    (["{run}", "--model", REVISED, "--phi", "95"], "phi = 95.0"),
    (["{run}", "--model", REVISED, "--flow", "pure-shear"], "rate = None"),
    (["{run}", "--model", REVISED, "--models", "cosserat"], "only with --compare"),
    (["{run}", "--model", "spencer"], "invalid choice"),
    (["{text}", "--model", REVISED], "theta_T_deg = 'x' is not a number"),
])
def test_cli_bad_input_exits_2_with_one_line(args, name, run_csv, tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,theta_T_deg\n0,45\n1,x\n")
    sub = {"{missing}": str(tmp_path / "none.csv"), "{run}": str(run_csv), "{text}": str(bad)}
    try:
        code = main(["fit", *[sub.get(a, a) for a in args]])
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert code == 2 and captured.out == ""
    assert len(err) == 1 and err[0].startswith("rpam: error:") and name in err[0], err


def test_acceptance_solve_noise_fit_from_a_fresh_shell(tmp_path):
    def rpam_cli(*args):
        return subprocess.run([sys.executable, "-m", "rpam", *args], capture_output=True, text=True, cwd=tmp_path)

    p = rpam_cli("solve", REVISED, "--phi", "35", "--h", "2", "-o", "run.csv")
    assert p.returncode == 0, p.stderr
    # the line of Python that adds noise (docs/fitting.md)
    code = ("import numpy as np; L = open('run.csv').read().splitlines(); k = next(j for j, l in "
            "enumerate(L) if l.startswith('t_s')); c = L[k].split(',').index('theta_T_deg'); "
            "g = np.random.default_rng(1); out = L[:k+1] + [','.join(f[:c] + [repr(float(f[c]) + "
            "g.normal(0, 1))] + f[c+1:]) for f in (l.split(',') for l in L[k+1:])]; "
            "open('noisy.csv', 'w').write('\\n'.join(out) + '\\n')")
    assert subprocess.run([sys.executable, "-c", code], cwd=tmp_path).returncode == 0
    p = rpam_cli("fit", "noisy.csv", "--model", REVISED, "--free", "h")
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    lo, hi = map(float, re.fullmatch(r"interval = \[(.*), (.*)\]", lines[1]).groups())
    assert lo <= 2.0 <= hi and hi - lo < 0.02
