"""Property-based fuzzing of solve, solve_batch, the CSV writer and the CLI (Hypothesis).

Every generated case either returns finite arrays where the model is defined (masked
samples only for the Cosserat-type model, where (34b) has no real solution) or raises
ParameterError naming a parameter; never another exception, a silent NaN, or output over
the caps. The seed is printed in the test summary (replay: RPAM_FUZZ_SEED=<seed>), with
the counts of returned and refused cases. RPAM_FUZZ_EXAMPLES scales the number of cases.
"""

import io
import os
import random
from contextlib import redirect_stderr, redirect_stdout

import numpy as np
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

import rpam
from rpam import ParameterError
from rpam._cli import main

from . import _stats

SEED = int(os.environ.get("RPAM_FUZZ_SEED", random.SystemRandom().randrange(2**32)))
SCALE = float(os.environ.get("RPAM_FUZZ_EXAMPLES", "1"))
_stats.FUZZ["seed"] = SEED

SPECIAL = [0, 0.0, -0.0, -1, 1, -1.0, 1e-300, 5e-324, -5e-324, 1e300, -1e300, 1e18,
           float("nan"), float("inf"), -float("inf"), 10**400, True, "35", "", None, [1, 2]]


def around(lo, hi):
    """Values inside a range, at its edges and just beyond, and specials."""
    eps = max(abs(lo), abs(hi), 1.0) * 1e-12
    return st.one_of(
        st.floats(lo, hi),
        st.sampled_from([lo, hi, lo - eps, hi + eps, lo + eps, hi - eps, -hi, 2 * hi]),
        st.sampled_from(SPECIAL),
        st.floats(allow_nan=True, allow_infinity=True),
    )


MODELS = list(rpam.MODELS) + ["bogus"]
small_time = st.one_of(st.floats(0.01, 30.0), st.sampled_from([1e-9, 1e5, 1e6, 0.0, -1.0]),
                       st.sampled_from(SPECIAL))
n_points = st.one_of(st.none(), st.integers(2, 300), st.sampled_from([0, 1, 200_001, 200_002, 10**9]),
                     st.sampled_from([2.0, 2.5, float("nan"), "10", True]))


VALID = {
    "phi": st.floats(0.5, 90.0), "h": st.one_of(st.floats(0.0, 50.0), st.just(-1.0)),
    "theta0": st.floats(-3600.0, 3600.0), "A": st.floats(1e-3, 2.0), "omega": st.floats(-3.0, 3.0),
    "gamma_dot": st.floats(-5.0, 5.0), "t_end": st.floats(0.05, 30.0),
}
WILD = {
    "phi": around(0.0, 90.0), "h": around(0.0, 1000.0), "theta0": around(-3600.0, 3600.0),
    "A": around(0.0, 100.0), "omega": around(-100.0, 100.0), "gamma_dot": around(-100.0, 100.0),
    "t_end": small_time,
}


@st.composite
def cases(draw):
    """Half the cases valid in every field; the others wild in one field or in all."""
    model = draw(st.sampled_from(MODELS))
    flow = draw(st.sampled_from(["rpam", "rpam", "simple-shear", "nope"]))
    method = draw(st.sampled_from(["adaptive", "adaptive", "euler", "rk4"]))
    mode = draw(st.sampled_from(["valid", "valid", "one", "all"]))
    wild = draw(st.sampled_from(list(WILD))) if mode == "one" else None

    def value(name):
        use_wild = mode == "all" or name == wild
        return draw(WILD[name] if use_wild else VALID[name])

    kw = dict(flow=flow, method=method)
    kw["phi"] = value("phi") if model != "coaxial" or mode != "valid" else None
    kw["h"] = value("h") if model == "revised-double-shearing" or mode == "all" else None
    kw["theta0"] = value("theta0")
    if flow == "simple-shear":
        kw["gamma_dot"] = value("gamma_dot")
        if mode == "all":
            kw["A"] = value("A")
    else:
        kw["A"] = value("A") if draw(st.booleans()) else None
        kw["omega"] = value("omega") if draw(st.booleans()) else None
    kw["t_end"] = value("t_end")
    kw["n_points"] = draw(st.one_of(st.none(), st.integers(2, 300))) if mode != "all" else draw(n_points)
    if method == "euler":
        t = kw["t_end"] if isinstance(kw["t_end"], float) and kw["t_end"] > 0 else 1.0
        valid_dt = st.integers(1, 20_000).map(lambda k: t / k)
        kw["dt"] = draw(valid_dt if mode == "valid" else st.one_of(valid_dt, around(0.0, 10.0)))
        if kw["n_points"] is not None and mode == "valid":
            kw["n_points"] = None
    return model, kw


def check_result(r, model, kw):
    n = r.t.size
    if isinstance(kw.get("n_points"), int) and not isinstance(kw["n_points"], bool):
        assert n == kw["n_points"]
    assert 2 <= n <= 200_001
    for name in ("t", "theta_D", "theta_E", "E_alpha", "E_beta", "D_alpha", "D_beta"):
        a = getattr(r, name)
        assert a.shape == (n,) and np.isfinite(a).all(), name
    if r.is_band:
        assert model == "free-rotating"
        assert np.isfinite(r.theta_T_lower).all() and np.isfinite(r.theta_T_upper).all()
        return
    mask = np.ma.getmaskarray(r.theta_T)
    if model != "cosserat":
        assert not mask.any()
    else:
        assert mask.any() == (not r.success) and (r.success or "no real solution" in r.message)
    assert np.isfinite(r.theta_T.data[~mask]).all() and np.isfinite(r.i.data[~mask]).all()
    np.testing.assert_allclose(r.i.data[~mask], (r.theta_D - r.theta_T.data)[~mask], rtol=0, atol=1e-9)


def _count(key):
    _stats.FUZZ[key] = _stats.FUZZ.get(key, 0) + 1


FUZZ_SETTINGS = dict(deadline=None, database=None, suppress_health_check=list(HealthCheck))


@seed(SEED)
@settings(max_examples=int(6000 * SCALE), **FUZZ_SETTINGS)
@given(cases())
def test_fuzz_solve(case):
    model, kw = case
    try:
        r = rpam.solve(model, **kw)
    except ParameterError as exc:
        assert exc.name and str(exc).startswith(f"{exc.name} = ") and "\n" not in str(exc)
        _count("solve refused")
        return
    check_result(r, model, kw)
    _count("solve returned")


@seed(SEED + 1)
@settings(max_examples=int(2000 * SCALE), **FUZZ_SETTINGS)
@given(cases(), st.data())
def test_fuzz_batch_and_csv(case, data):
    model, kw = case
    tame = data.draw(st.booleans())
    phis = data.draw(st.lists(VALID["phi"] if tame else around(0.0, 90.0), min_size=1, max_size=6))
    theta0s = data.draw(st.lists(VALID["theta0"] if tame else around(-3600.0, 3600.0),
                                 min_size=1, max_size=6))
    kw = dict(kw, phi=np.array(phis, dtype=object).reshape(-1, 1) if model != "coaxial" else None,
              theta0=theta0s)
    if isinstance(kw.get("h"), float) and model == "revised-double-shearing":
        kw["h"] = [kw["h"], 2.0]  # broadcasts only when there is one theta0: both outcomes arise
    try:
        b = rpam.solve_batch(model, **kw)
    except ParameterError as exc:
        assert exc.name and "\n" not in str(exc)
        _count("batch refused")
        return
    except ValueError as exc:  # shapes that do not broadcast
        assert "broadcast" in str(exc)
        _count("batch refused")
        return
    for r in b:
        check_result(r, model, {})
    text = b.to_csv(vary="theta0") if len(b) > 1 else b[0].to_csv()
    assert len(text) < 400 * len(b) * b[0].t.size + 10_000  # bounded output
    meta, cols = rpam.read_csv(text)
    assert meta["model"] == model
    first = b[0].columns()
    k = b[0].t.size
    for name, arr in first.items():
        got = np.ma.getdata(cols[name])[:k]
        ok = ~np.ma.getmaskarray(arr)
        assert np.array_equal(got[ok], np.ma.getdata(arr)[ok])
    _count("batch returned")


FLAGS = {"phi": "--phi", "h": "--h", "theta0": "--theta0", "A": "--A", "omega": "--omega",
         "gamma_dot": "--gamma-dot", "t_end": "--t-end", "n_points": "--n-points", "dt": "--dt"}


@seed(SEED + 2)
@settings(max_examples=int(2000 * SCALE), **FUZZ_SETTINGS)
@given(cases())
def test_fuzz_cli(case):
    model, kw = case
    argv = ["solve", model, "--flow", kw.pop("flow"), "--method", kw.pop("method")]
    for k, v in kw.items():
        if v is not None and not isinstance(v, list):
            argv += [FLAGS[k], str(v)]
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse: unknown choice or not a number
            code = exc.code
    lines = err.getvalue().strip().splitlines()
    if code == 0:
        meta, cols = rpam.read_csv(out.getvalue())
        assert meta["model"] == model and np.isfinite(cols["t_s"]).all()
        assert all(ln.startswith("rpam: note:") for ln in lines)
        _count("cli returned")
    else:
        assert code == 2 and out.getvalue() == ""
        assert len(lines) == 1 and lines[0].startswith("rpam: error:"), lines
        _count("cli refused")
