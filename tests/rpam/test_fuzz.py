"""Property-based fuzzing of solve, solve_batch, the CSV writer and the CLI (Hypothesis),
deterministic: one fixed seed, no example database, so the same commit passes or fails the
same way every time. The properties are in tests/_fuzz.py; benchmarks/fuzz.py runs them
with random seeds for as long as asked (the hunt for new failures happens there, not in
CI). A failure either finds becomes a named regression test below.

RPAM_FUZZ_SEED replays another seed (one that benchmarks/fuzz.py printed);
RPAM_FUZZ_EXAMPLES scales the number of cases. The seed and the counts of returned and
refused cases are printed in the test summary.
"""

import io
import math
import os
from contextlib import redirect_stderr, redirect_stdout

import numpy as np
import pytest

import rpam
from rpam._cli.main import main

from tests import _fuzz, _stats

#: The suite's seed (any fixed number; changing it is a change of the test like any other).
FIXED_SEED = 20261215
SEED = int(os.environ.get("RPAM_FUZZ_SEED", FIXED_SEED))
SCALE = float(os.environ.get("RPAM_FUZZ_EXAMPLES", "1"))
_stats.FUZZ["seed"] = SEED


def _count(key):
    _stats.FUZZ[key] = _stats.FUZZ.get(key, 0) + 1


_TESTS = _fuzz.hypothesis_tests(SEED, SCALE, _count)
test_fuzz_solve = _TESTS["solve"]
test_fuzz_batch_and_csv = _TESTS["batch"]
test_fuzz_cli = _TESTS["cli"]


# --- failures the fuzz found, as named regression tests ---------------------------------
# Issue 12, seed 912758730. A subnormal phi made the coefficient 1 / (2 sin phi) infinite;
# under simple shear at gamma_dot = 0 the adaptive work bound was then inf x 0 = NaN, which
# refused nothing, and the integrator ran out of steps (a RuntimeError traceback).
SUBNORMAL_CLI = ["solve", "double-shearing", "--flow", "simple-shear", "--method", "adaptive",
                 "--phi", "2.2250738585e-313", "--gamma-dot", "0", "--t-end", "1"]


def _run_cli(argv):
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue().strip().splitlines()


def test_regression_subnormal_phi_simple_shear_at_rest_cli():
    code, out, lines = _run_cli(SUBNORMAL_CLI)
    assert code == 2 and out == ""
    assert lines == ["rpam: error: phi = 2.2250738585e-313 is not allowed: 1e-06 <= phi <= 90 [deg]"]


def test_regression_subnormal_phi_simple_shear_at_rest_api():
    with pytest.raises(rpam.ParameterError) as e:
        rpam.solve("double-shearing", flow="simple-shear", gamma_dot=0, phi=2.2250738585e-313, t_end=1)
    assert e.value.name == "phi" and e.value.allowed == "1e-06 <= phi <= 90 [deg]"


# Issue 12: batched over phi = [5e-324], Euler returned -inf in theta_T with success True.
def test_regression_subnormal_phi_euler_batch():
    with pytest.raises(rpam.ParameterError) as e:
        rpam.solve_batch("double-shearing", phi=[5e-324], theta0=0, t_end=1, method="euler", dt=1)
    assert e.value.name == "phi" and e.value.value == 5e-324


# Seed 2808161715 (2026-12-24). Cyclic simple shear, adaptive, t_end = 5e-324 s: the output
# times t = linspace(0, t_end, 2001) repeat (half of them 0, half 5e-324), and the piecewise
# integrator moved on past the last piece after landing once on its end, while outputs at
# that same time were left: "adaptive integration needed more than the allowed steps"
# (a RuntimeError traceback from the CLI).
TINY_CLI = ["solve", "double-shearing", "--flow", "cyclic-simple-shear", "--method", "adaptive",
            "--phi", "1", "--theta0", "0", "--gamma-dot", "1", "--gamma-amplitude", "1",
            "--t-end", "5e-324"]


def test_regression_cyclic_shear_over_a_subnormal_duration_cli():
    code, out, lines = _run_cli(TINY_CLI)
    assert code == 0 and lines == [] and out.count("\n") > 2000


@pytest.mark.parametrize("t_end", [5e-324, 1e-323, 1e-321])
def test_regression_cyclic_shear_over_a_subnormal_duration_api(t_end):
    """The run succeeds; theta_T stays at theta_T^0 within the rate times t_end (the rate of
    the same start over t_end = 1e-300 s, whose output times are distinct)."""
    kw = dict(flow="cyclic-simple-shear", gamma_dot=1.0, gamma_amplitude=1.0, phi=1.0, theta0=0.0,
              method="adaptive")
    r = rpam.solve("double-shearing", t_end=t_end, **kw)
    ref = rpam.solve("double-shearing", t_end=1e-300, **kw)
    rate = abs(float(ref.theta_T[-1])) / 1e-300  # [deg/s]
    assert r.success and r.t.size == 2001 and np.all(np.isfinite(r.theta_T))
    assert np.all(np.abs(r.theta_T) <= 2 * rate * t_end) and r.theta_T[-1] != 0.0


@pytest.mark.parametrize("model,extra", [("double-shearing", {}), ("revised-double-shearing", {"h": 1000})])
@pytest.mark.parametrize("flow", ["rpam", "simple-shear"])
def test_the_smallest_phi_keeps_every_solve_finite(model, extra, flow):
    """At phi = PHI_MIN with the largest rates: the work bound is finite (it refuses the
    adaptive solve, naming t_end) and the longest Euler run returns finite angles."""
    rates = dict(A=100.0, omega=100.0) if flow == "rpam" else dict(gamma_dot=100.0)
    kw = dict(model=model, phi=rpam.PHI_MIN, flow=flow, **rates, **extra)
    with pytest.raises(rpam.ParameterError) as e:
        rpam.solve(**kw, t_end=1.0)
    assert e.value.name == "t_end" and "e+" in str(e.value).split("(here ")[1]
    r = rpam.solve(**kw, t_end=1e5, method="euler", dt=10.0, n_points=2)
    assert np.isfinite(r.theta_T.data).all() and not r.success and r.euler_stability > 1e10
    at_rest = rpam.solve(model, phi=rpam.PHI_MIN, flow="simple-shear", gamma_dot=0.0, t_end=1e5, **extra)
    assert at_rest.success and np.all(at_rest.theta_T == 45.0)


def test_smallest_phi_is_just_inside_and_just_below_is_refused():
    assert rpam.solve("double-shearing", phi=rpam.PHI_MIN, t_end=1e-3).success
    with pytest.raises(rpam.ParameterError, match=r"^phi = 9\.9e-07 is not allowed"):
        rpam.solve("double-shearing", phi=0.99e-6, t_end=1e-3)


# --- Euler's stability limit (issue 12) -------------------------------------------------
def test_euler_beyond_its_stability_limit_says_so():
    """phi = 1, theta0 = 0, t_end = dt = 1: one step of 2A dt / sin phi = 14.4 (the issue's
    case, which returned theta_T = -419.75 deg silently)."""
    r = rpam.solve("double-shearing", phi=1, theta0=0, t_end=1, method="euler", dt=1)
    expected = 2 * rpam.DEFAULTS["A"] * 1.0 / math.sin(math.radians(1.0))
    assert r.euler_stability == pytest.approx(expected, rel=1e-12) and expected == pytest.approx(14.4, abs=0.01)
    assert not r.success and not r.euler_stable
    assert r.message.startswith("Euler beyond its stability limit: dt x max|df/dtheta_T| = 14.4 >= 2")
    assert "use dt < 0.139 s or method='adaptive'" in r.message
    meta, _ = rpam.read_csv(r.to_csv())
    assert float(meta["euler_stability"]) == r.euler_stability and meta["message"] == r.message


@pytest.mark.parametrize("model,h", [("double-shearing", None), ("revised-double-shearing", 2.0)])
def test_euler_stability_limit_both_sides(model, h):
    """dt chosen for dt x max|df/dtheta_T| = 1.9 and 2.1: stable, then not."""
    A, phi = rpam.DEFAULTS["A"], 35.0
    L = 2 * A * (1.0 if h is None else h) / math.sin(math.radians(phi))
    for ratio, ok in ((1.9, True), (2.1, False)):
        dt = ratio / L
        r = rpam.solve(model, phi=phi, h=h, t_end=200 * dt, method="euler", dt=dt)
        assert r.euler_stability == pytest.approx(ratio, rel=1e-12)
        assert r.success is ok and (r.message == "ok") is ok


def test_euler_at_the_papers_steps_is_far_inside_the_limit():
    """Table 1's largest step, 0.02 s (the smaller ones are further inside)."""
    r = rpam.solve("double-shearing", phi=35, A=0.02 * math.pi, omega=0.1 * math.pi, t_end=3,
                   method="euler", dt=2e-2)
    assert r.success and r.euler_stability == pytest.approx(0.00438, abs=1e-5)


def test_euler_stability_in_a_batch_is_per_set():
    b = rpam.solve_batch("double-shearing", phi=[1.0, 35.0], t_end=1, method="euler", dt=0.5)
    assert [r.success for r in b] == [False, True]
    text = b.to_csv()
    assert "# euler_stability" not in text  # differs per curve: in each curve's message
    assert "phi_deg=1.0; message: Euler beyond its stability limit" in text


def test_cli_prints_one_warning_line_beyond_the_limit(tmp_path):
    out = tmp_path / "r.csv"
    code, stdout, lines = _run_cli(["solve", "double-shearing", "--phi", "1", "--theta0", "0",
                                    "--t-end", "1", "--method", "euler", "--dt", "1", "-o", str(out)])
    assert code == 0 and stdout == "" and out.exists()
    assert len(lines) == 1 and lines[0].startswith("rpam: warning: Euler beyond its stability limit")
    code, _, lines = _run_cli(["solve", "double-shearing", "--phi", "35", "--t-end", "1",
                               "--method", "euler", "--dt", "1e-3", "-o", str(out)])
    assert code == 0 and lines == []
