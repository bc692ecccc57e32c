"""The fuzz properties of solve, solve_batch, the CSV writer and the CLI, shared by the
test suite (tests/rpam/test_fuzz.py, one fixed seed: deterministic) and the hunt outside it
(benchmarks/fuzz.py, random seeds for as long as asked).

Every generated case either returns finite arrays where the model is defined (masked
samples only for the Cosserat-type model, where (34b) has no real solution; an Euler run
beyond its stability limit says so in ``success`` and ``message``) or raises
ParameterError naming a parameter; never another exception, a silent NaN, or output over
the caps.
"""

import atexit
import contextlib
import functools
import io
import math
import os
import shutil
import tempfile
from contextlib import redirect_stderr, redirect_stdout

import numpy as np
import pytest
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

import rpam
from rpam import ParameterError
from rpam._cli.main import main

SPECIAL = [0, 0.0, -0.0, -1, 1, -1.0, 1e-300, 5e-324, -5e-324, 2.2250738585e-313, 1e300, -1e300, 1e18,
           rpam.PHI_MIN, rpam.PHI_MIN * (1 - 1e-12),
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




# --- tables of L(t) for flow="table": the same contents in every run, in a folder of this process
_TABLE_DIR = tempfile.mkdtemp(prefix="rpam-fuzz-tables-")
atexit.register(shutil.rmtree, _TABLE_DIR, True)
_TABLE_HEADER = "t_s,L11_per_s,L12_per_s,L21_per_s,L22_per_s"


def _table(name, rows=None, raw=None):
    path = os.path.join(_TABLE_DIR, name)
    if raw is not None:
        with open(path, "wb") as fh:
            fh.write(raw)
    elif rows is not None:
        with open(path, "w") as fh:
            fh.write("# fuzz table\n" + _TABLE_HEADER + "\n")
            fh.writelines(",".join(repr(float(x)) for x in row) + "\n" for row in rows)
    return path


def _tables():
    t = np.linspace(0.0, 40.0, 81)
    s, c = 0.1 * np.sin(0.6 * t), 0.1 * np.cos(0.6 * t)
    rng = np.random.default_rng(15)
    tz = np.concatenate(([0.0], np.sort(rng.uniform(0.0, 30.0, 28)), [30.0]))
    z11 = rng.uniform(-1.0, 1.0, tz.size)
    valid = [
        _table("rpam.csv", zip(t, s, 2 * c, 0 * c, -s)),  # a field like (8), to 40 s
        _table("shear.csv", [(0, 0, 0.5, 0, 0), (1e5, 0, 0.5, 0, 0)]),  # 2 rows to 1e5 s
        _table("zigzag.csv", zip(tz, z11, rng.uniform(-2, 2, tz.size), rng.uniform(-2, 2, tz.size), -z11)),
    ]
    os.makedirs(os.path.join(_TABLE_DIR, "folder.csv"), exist_ok=True)
    hostile = [
        _table("short.csv", [(0, 0, 1, 0, 0), (0.25, 0, -1, 0, 0), (0.5, 0, 1, 0, 0)]),  # t_end beyond
        _table("extreme.csv", [(0, 100, 100, -100, -100), (1, -100, -100, 100, 100)]),  # largest rates
        _table("nan.csv", raw=f"{_TABLE_HEADER}\n0,0,0,0,0\n1,nan,0,0,0\n".encode()),
        _table("decreasing.csv", raw=f"{_TABLE_HEADER}\n0,0,0,0,0\n2,0,0,0,0\n1,0,0,0,0\n".encode()),
        _table("trace.csv", raw=f"{_TABLE_HEADER}\n0,1,0,0,0\n1,1,0,0,0\n".encode()),
        _table("binary.csv", raw=b"\x89PNG\r\n\x1a\n\0\0" + bytes(range(256))),
        _table("text.csv", raw=b"not a table\n"),
        os.path.join(_TABLE_DIR, "folder.csv"),
        os.path.join(_TABLE_DIR, "missing.csv"),
    ]
    return valid, hostile


VALID_TABLES, HOSTILE_TABLES = _tables()

VALID = {
    "phi": st.floats(0.5, 90.0), "h": st.one_of(st.floats(0.0, 50.0), st.just(-1.0)),
    "theta0": st.floats(-3600.0, 3600.0), "A": st.floats(1e-3, 2.0), "omega": st.floats(-3.0, 3.0),
    "gamma_dot": st.floats(-5.0, 5.0), "t_end": st.floats(0.05, 30.0),
    "rate": st.floats(1e-3, 2.0), "angle": st.one_of(st.none(), st.floats(-360.0, 360.0)),
    "gamma_dot_cyclic": st.floats(1e-3, 5.0), "gamma_amplitude": st.floats(0.05, 5.0),
    "shape": st.sampled_from([None, "triangle", "sine"]), "flow_file": st.sampled_from(VALID_TABLES),
    "chi": st.one_of(st.none(), st.just(0.0), st.floats(0.0, 20.0)),
}
WILD = {
    "phi": around(0.0, 90.0), "h": around(0.0, 1000.0), "theta0": around(-3600.0, 3600.0),
    "A": around(0.0, 100.0), "omega": around(-100.0, 100.0), "gamma_dot": around(-100.0, 100.0),
    "t_end": small_time,
    "rate": around(0.0, 100.0), "angle": around(-360.0, 360.0), "gamma_dot_cyclic": around(0.0, 100.0),
    "gamma_amplitude": around(1e-6, 100.0),
    "shape": st.sampled_from(["triangle", "sine", "square", "", "Sine", 3, None]),
    "flow_file": st.one_of(st.sampled_from(VALID_TABLES + HOSTILE_TABLES), st.sampled_from(SPECIAL)),
    "chi": around(0.0, 90.0),
}


@st.composite
def cases(draw):
    """Half the cases valid in every field; the others wild in one field or in all."""
    model = draw(st.sampled_from(MODELS))
    flow = draw(st.sampled_from(["rpam", "rpam", "simple-shear", "pure-shear", "cyclic-simple-shear",
                                 "table", "nope"]))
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
    if model in ("double-shearing", "revised-double-shearing", "cosserat") or mode == "all":
        kw["chi"] = value("chi")
    if flow == "simple-shear":
        kw["gamma_dot"] = value("gamma_dot")
        if mode == "all":
            kw["A"] = value("A")
    elif flow == "pure-shear":
        kw["rate"] = value("rate")
        kw["angle"] = value("angle")
        if mode == "all":
            kw["gamma_amplitude"] = value("gamma_amplitude")
    elif flow == "cyclic-simple-shear":
        kw["gamma_dot"] = value("gamma_dot_cyclic")
        kw["gamma_amplitude"] = value("gamma_amplitude")
        kw["shape"] = value("shape")
        if mode == "all":
            kw["rate"] = value("rate")
    elif flow == "table":
        kw["flow_file"] = value("flow_file")
        if mode == "all":
            kw["shape"] = value("shape")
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
    if r.params.get("chi") is None:
        assert r.D_v is None and r.eps_v is None and kw.get("chi") is None
    else:  # eq (17a) at every real sample, and its integral up to the first sample that is not
        assert r.params["chi"] < r.params["phi"] and kw.get("chi", r.params["chi"]) == r.params["chi"]
        assert np.isfinite(r.D_v.data[~mask]).all()
        ok = ~np.ma.getmaskarray(r.eps_v)
        assert np.isfinite(r.eps_v.data[ok]).all() and (ok.all() or not r.success)
    check_euler_stability(r)


def table_radius(path):
    """The largest radius of the strain-rate circle of a table, read here: |(L11 - L22,
    L12 + L21)| at the rows (linear between rows, so largest at one)."""
    with open(path) as fh:
        rows = [ln.split(",") for ln in fh if ln.strip() and not ln.startswith("#")][1:]
    L = np.array(rows, dtype=float)[:, 1:]
    return float(np.max(np.hypot(L[:, 0] - L[:, 3], L[:, 1] + L[:, 2])))


def euler_stability(r):
    """dt x max|df/dtheta_T|, written out from the paper's rates: 2 |c| R dt with
    c = 1/(2 sin phi) (18b) or -h/(2 sin phi) (26b), R the strain-rate circle's radius (2A for
    the RPAM field, |gamma_dot| for simple shear and its cycles, 2 rate for pure shear, the
    largest at a row of a table)."""
    p = r.params
    chi = math.radians(p.get("chi") or 0.0)  # (17b), (25b): sin phi -> sin(phi - chi) / cos chi
    c = math.cos(chi) / (2.0 * math.sin(math.radians(p["phi"]) - chi))
    if r.model == "revised-double-shearing":
        c *= -p["h"]
    R = {"rpam": lambda: 2.0 * p["A"], "pure-shear": lambda: 2.0 * p["rate"],
         "table": lambda: table_radius(p["flow_file"])}.get(r.flow, lambda: abs(p["gamma_dot"]))()
    return 2.0 * abs(c) * R * p["dt"]


def check_euler_stability(r):
    if r.method != "euler":
        assert r.euler_stability is None
        return
    ratio = euler_stability(r)
    assert math.isfinite(r.euler_stability)
    assert r.euler_stability == pytest.approx(ratio, rel=1e-12)
    assert r.success == (r.euler_stability < 2.0)
    assert r.success or r.message.startswith("Euler beyond its stability limit")


FLAGS = {"phi": "--phi", "h": "--h", "theta0": "--theta0", "A": "--A", "omega": "--omega",
         "gamma_dot": "--gamma-dot", "t_end": "--t-end", "n_points": "--n-points", "dt": "--dt",
         "rate": "--rate", "angle": "--angle", "gamma_amplitude": "--gamma-amplitude",
         "shape": "--shape", "flow_file": "--flow-file", "chi": "--chi"}


# --- the properties: plain functions of a drawn case (the tests and benchmarks/fuzz.py
# --- wrap them with Hypothesis's given/seed/settings) -----------------------------------
def prop_solve(case, count=lambda key: None):
    """rpam.solve returns finite arrays where the model is defined, or refuses in one line."""
    model, kw = case
    try:
        r = rpam.solve(model, **kw)
    except ParameterError as exc:
        assert exc.name and str(exc).startswith(f"{exc.name} = ") and "\n" not in str(exc)
        count("solve refused")
        return
    check_result(r, model, kw)
    count("solve returned")


def batch_kwargs(case, data):
    """A solve_batch call drawn from a case: lists of phi and theta0 (and two h)."""
    model, kw = case
    tame = data.draw(st.booleans())
    phis = data.draw(st.lists(VALID["phi"] if tame else around(0.0, 90.0), min_size=1, max_size=6))
    theta0s = data.draw(st.lists(VALID["theta0"] if tame else around(-3600.0, 3600.0),
                                 min_size=1, max_size=6))
    kw = dict(kw, phi=np.array(phis, dtype=object).reshape(-1, 1) if model != "coaxial" else None,
              theta0=theta0s)
    if isinstance(kw.get("h"), float) and model == "revised-double-shearing":
        kw["h"] = [kw["h"], 2.0]  # broadcasts only when there is one theta0: both outcomes arise
    return model, kw


def prop_batch(model, kw, count=lambda key: None):
    """solve_batch: every set as in prop_solve, and its CSV reads back bit for bit."""
    try:
        b = rpam.solve_batch(model, **kw)
    except ParameterError as exc:
        assert exc.name and "\n" not in str(exc)
        count("batch refused")
        return
    except ValueError as exc:  # shapes that do not broadcast
        assert "broadcast" in str(exc)
        count("batch refused")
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
    count("batch returned")


def cli_argv(case):
    model, kw = case
    kw = dict(kw)
    argv = ["solve", model, "--flow", kw.pop("flow"), "--method", kw.pop("method")]
    for k, v in kw.items():
        if v is not None and not isinstance(v, list):
            argv += [FLAGS[k], str(v)]
    return argv


def prop_cli(case, count=lambda key: None):
    """rpam solve: CSV and notes (or one warning) with status 0, or one error line and 2."""
    model, _ = case
    argv = cli_argv(case)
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
        assert len(lines) <= 1, lines
        if meta["message"].startswith("Euler beyond"):
            assert lines == [f"rpam: warning: {meta['message']}"]
        else:
            assert all(ln.startswith("rpam: note:") for ln in lines)
        count("cli returned")
    else:
        assert code == 2 and out.getvalue() == ""
        assert len(lines) == 1 and lines[0].startswith("rpam: error:"), lines
        count("cli refused")


#: Hypothesis settings of every fuzz run: no example database (a run depends on its seed
#: alone), no deadline (the machine is shared), every health check off (the strategies
#: are meant to be wild).
FUZZ_SETTINGS = dict(deadline=None, database=None, suppress_health_check=list(HealthCheck))
#: Examples per property at scale 1 (the test suite's run; 6000, 2000 and 2000 until the suite
#: ran past its ~12 minutes on a slow day: these take about a third of their 140 s).
EXAMPLES = {"solve": 2000, "batch": 500, "cli": 700}


@contextlib.contextmanager
def local_constants_pinned():
    """Hypothesis without the constants it collects from our own source.

    Hypothesis (6.131 and later) mixes into its draws literal constants it scans from
    every *local* module in ``sys.modules`` when a draw is made. Which of ours are imported
    then depends on what ran before (the whole suite imports the app and benchmarks/soak.py;
    ``pytest tests/rpam/test_fuzz.py`` alone does not; benchmarks/fuzz.py runs as a script), so
    one seed drew different cases in different runs: issue 12's seed 912758730 failed in the
    suite and passed alone. With the pool pinned empty a seed draws the same cases wherever
    it runs. The edge values we want drawn are in SPECIAL and ``around`` already.
    """
    from hypothesis.internal.conjecture import providers

    try:
        original, empty = providers._get_local_constants, providers.Constants()
    except AttributeError as exc:  # pragma: no cover - a Hypothesis whose internals moved
        raise RuntimeError(
            "tests/_fuzz.py: Hypothesis no longer has providers._get_local_constants; "
            "re-check how it collects local constants so that a fuzz seed still replays"
        ) from exc
    providers._get_local_constants = lambda: empty
    providers.CONSTANTS_CACHE.cache.clear()
    try:
        yield
    finally:
        providers._get_local_constants = original
        providers.CONSTANTS_CACHE.cache.clear()


def _pinned(test):
    @functools.wraps(test)
    def run():
        with local_constants_pinned():
            test()

    return run


def hypothesis_tests(seed_value, scale=1.0, count=lambda key: None):
    """The three properties as Hypothesis tests seeded from ``seed_value``:
    {"solve": fn, "batch": fn, "cli": fn}, each callable with no arguments. The same seed
    draws the same cases in any process (:func:`local_constants_pinned`)."""

    def n(name):
        return max(1, int(EXAMPLES[name] * scale))

    @seed(seed_value)
    @settings(max_examples=n("solve"), **FUZZ_SETTINGS)
    @given(cases())
    def fuzz_solve(case):
        prop_solve(case, count)

    @seed(seed_value + 1)
    @settings(max_examples=n("batch"), **FUZZ_SETTINGS)
    @given(cases(), st.data())
    def fuzz_batch(case, data):
        prop_batch(*batch_kwargs(case, data), count)

    @seed(seed_value + 2)
    @settings(max_examples=n("cli"), **FUZZ_SETTINGS)
    @given(cases())
    def fuzz_cli(case):
        prop_cli(case, count)

    return {"solve": _pinned(fuzz_solve), "batch": _pinned(fuzz_batch), "cli": _pinned(fuzz_cli)}


