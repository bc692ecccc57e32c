"""The explorer's data tab, without a server: an `rpam solve` CSV with seeded noise is
uploaded, drawn on the explorer's plots (the points are rpam's Measured arrays), fitted
(the true h inside the interval rpam prints), and "Use these values" moves the explorer;
hostile uploads give one line each and keep the last good data; the tab and the points add
nothing to a fresh session's document."""

import html
import sys
from pathlib import Path

import numpy as np
import pytest

import rpam

APP = Path(__file__).resolve().parents[2] / "app"
sys.path.insert(0, str(APP))

pytest.importorskip("panel")
from rpam_explorer import Explorer, explorer as explorer_module  # noqa: E402
from .._dropper import drop  # noqa: E402
from ._helpers import drawn  # noqa: E402
from rpam_explorer.views.flow_controls import UPLOAD_MAX_BYTES  # noqa: E402

H_TRUE = 3.0  # not the explorer's default h (2), so that "Use these values" moves it


def noisy_csv(model="revised-double-shearing", sigma=1.0, seed=1, n_points=201, **kw):
    """The CSV `rpam solve` writes (Result.to_csv), its theta_T_deg with Gaussian noise."""
    kw = {"phi": 35.0, **({"h": H_TRUE} if model == "revised-double-shearing" else {}), **kw}
    lines = rpam.solve(model, n_points=n_points, **kw).to_csv().splitlines()
    k = next(j for j, line in enumerate(lines) if line.startswith("t_s"))
    c = lines[k].split(",").index("theta_T_deg")
    g = np.random.default_rng(seed)
    rows = []
    for line in lines[k + 1:]:
        f = line.split(",")
        f[c] = repr(float(f[c]) + float(g.normal(0.0, sigma)))
        rows.append(",".join(f))
    return ("\n".join(lines[:k + 1] + rows) + "\n").encode()


GOOD = noisy_csv()


@pytest.fixture
def ex():
    e = Explorer()
    yield e
    e._release()


@pytest.fixture
def dv(ex):
    return ex.build("data")


def message(dv):
    return dv.message.object if dv.message.visible else ""


def test_the_fit_recovers_h_inside_the_printed_interval(ex, dv):
    m = dv.receive("noisy.csv", GOOD)
    assert m is not None and not message(dv)
    assert m.n == 201 and m.kind == "theta_T" and dv.from_meta
    assert "noisy.csv" in dv.info.object and "the file's metadata" in dv.info.object
    f = dv.fit()
    want = rpam.fit(rpam.read_measured(GOOD, name="noisy.csv"), "revised-double-shearing", free=["h"])
    assert f.free == ("h",) and f.estimates["h"] == pytest.approx(want.estimates["h"], rel=1e-9)
    iv = f.intervals["h"]
    assert iv.closed and iv.low < H_TRUE < iv.high
    # what the tab prints is rpam's text of the estimate and the interval, with RMS, AIC, BIC, n
    text = dv.fit_text.object
    for part in (f.estimate_text("h"), f.interval_text("h"), f"n = {f.n}", f"AIC = {f.aic:.2f}",
                 f"BIC = {f.bic:.2f}", f"RMS = {f.rms:.6g}", "converged: yes"):
        assert part in text, part
    assert not dv.use.disabled and not dv.download.disabled
    assert dv.csv_text() == f.to_csv() and dv.download.filename == "rpam-fit-revised-double-shearing.csv"


def test_use_these_values_moves_the_explorer_and_says_what_changed(ex, dv):
    ex.state.param.update(models=["double-shearing", "coaxial"], t_end=30.0)
    dv.receive("noisy.csv", GOOD)
    f = dv.fit()
    changed = dv.apply()
    s = ex.state
    assert s.h == f.estimates["h"] and s.phi == 35.0 and s.theta0 == 45.0
    assert "revised-double-shearing" in s.models and s.t_end == 20.0  # the data's span
    assert set(changed) == {"h", "models", "t_end"}
    # one solve followed: the explorer's curve of the model is the best fit
    assert ex.view.params["h"] == f.estimates["h"]
    curve = np.asarray(ex.figures.src_theta["revised-double-shearing"].data["ys"][0])
    best = rpam.solve("revised-double-shearing", **f.solve_kwargs(), t_end=20.0, n_points=curve.size)
    best = rpam.solve("revised-double-shearing", **f.solve_kwargs(), t_end=20.0)
    assert np.allclose(curve, drawn(best.theta_D, best.theta_T)[1], atol=1e-8)
    text = dv.applied.object
    assert "h: 2 →" in text and "Revised double-shearing added" in text and "t_end: 30 → 20 s" in text
    assert dv.apply() == {} and "already shows" in dv.applied.object


def test_use_these_values_sets_the_datas_flow(ex, dv):
    data = noisy_csv("double-shearing", sigma=0.5, flow="simple-shear", gamma_dot=0.05, t_end=20.0)
    dv.receive("shear.csv", data)
    dv.settings.model = "double-shearing"
    assert dv.settings.free == ["phi"]
    f = dv.fit()
    assert f.intervals["phi"].low < 35.0 < f.intervals["phi"].high
    changed = dv.apply()
    assert ex.state.flow == "simple-shear" and ex.state.gamma_dot == 0.05
    assert changed["flow"] == ("rpam", "simple-shear") and "Simple shear" in dv.applied.object
    assert ex.view.params["flow"] == "simple-shear" and ex.state.phi == f.estimates["phi"]


def test_data_without_metadata_takes_the_explorers_flow(ex, dv):
    r = rpam.solve("coaxial", flow="pure-shear", rate=0.02, angle=15.0, t_end=10.0, n_points=11)
    text = "t_s,theta_T_deg\n" + "".join(f"{float(t)!r},{float(v)!r}\n" for t, v in zip(r.t, r.theta_T))
    ex.state.param.update(flow="pure-shear", rate=0.02, angle=15.0)
    m = dv.receive("plain.csv", text.encode())
    assert not dv.from_meta and "the explorer's flow settings" in dv.info.object
    assert m.loading["flow"] == "pure-shear" and m.loading["rate"] == 0.02
    assert np.allclose(m.theta_D, np.asarray(r.theta_D), atol=1e-9)


def test_the_points_on_the_plots_are_rpams_measured_arrays(ex, dv):
    f = ex.figures
    assert f.src_theta_data is None  # nothing until data is loaded
    m = dv.receive("noisy.csv", GOOD)
    want = rpam.read_measured(GOOD, name="noisy.csv")
    th, ii = f.src_theta_data.data, f.src_i_data.data
    assert np.array_equal(th["x"], m.theta_D) and np.array_equal(th["y"], m.theta_T)
    assert np.array_equal(th["x"], want.theta_D) and np.array_equal(th["y"], want.theta_T)
    assert np.array_equal(ii["x"], m.t) and np.array_equal(ii["y"], want.i)
    ex.state.x_axis = "theta_D"  # the i plot's points follow the explorer's x-axis choice
    assert np.array_equal(f.src_i_data.data["x"], want.theta_D)
    ex.state.h = 1.0  # a solve leaves the points as they are
    assert np.array_equal(f.src_i_data.data["x"], want.theta_D)
    ex.state.x_axis = "t"
    assert np.array_equal(f.src_i_data.data["x"], want.t)
    labels = [getattr(item.label, "value", item.label) for item in f.i_legend.items]
    assert labels[-1] == "measured: noisy.csv (201 points)"
    assert f.src_theta_data in f.theta.select({"type": type(f.src_theta_data)})


def _table_bytes(rows, header="t_s,theta_T_deg"):
    return (header + "\n" + "".join(",".join(rows_k) + "\n" for rows_k in rows)).encode()


HOSTILE = {
    "text": (b"this is not a table\nat all\n", "t_s"),
    "nan": (_table_bytes([("0", "45"), ("1", "40"), ("2", "nan"), ("3", "30")]), "row 3"),
    "decreasing": (_table_bytes([("0", "45"), ("2", "40"), ("1", "35")]), "strictly increasing"),
    "binary": (b"t_s,theta_T_deg\n0,45\n\x00\x01\x02\xff\xfe", "binary"),
    "not-utf8": (b"t_s,theta_T_deg\n0,45\n1,\xff\xfe\n", "UTF-8"),
    "empty": (b"", "empty"),
    "no-angle": (_table_bytes([("0", "1"), ("1", "2")], header="t_s,x"), "theta_T_deg or i_deg"),
    "over-the-cap": (b"#" * (UPLOAD_MAX_BYTES + 1), "MB"),
}


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_a_hostile_upload_gives_one_line_and_keeps_the_last_good_data(ex, dv, case):
    good = dv.receive("good.csv", GOOD)
    f = dv.fit()
    before = {k: np.array(v) for k, v in ex.figures.src_i_data.data.items()}
    payload, needle = HOSTILE[case]
    assert dv.receive(f"{case}.csv", payload) is None
    text = message(dv)
    assert needle in text and f"{case}.csv" in text and "\n" not in text, text
    assert "Traceback" not in text and "the data loaded before (good.csv) are kept" in text
    assert dv.measured is good and dv.result is f and f.estimate_text("h") in dv.fit_text.object
    for k, v in before.items():
        assert np.array_equal(ex.figures.src_i_data.data[k], v)
    # the next good upload clears the message
    assert dv.receive("good.csv", GOOD) is not None and not message(dv)


def test_a_fit_that_rpam_refuses_keeps_the_last_fit(ex, dv):
    plain = "t_s,theta_T_deg\n" + "".join(f"{t},{45 - t}\n" for t in range(11))  # no metadata: no h
    dv.receive("plain.csv", plain.encode())
    f = dv.fit()
    dv.settings.free = []
    ex.state.h = -5.0  # h held fixed at the explorer's value, which rpam refuses
    assert dv.fit() is None
    text = message(dv)
    assert "h" in text and "the last good fit is kept" in text and "\n" not in text
    assert dv.result is f


def test_nothing_to_fit_before_an_upload(dv):
    assert dv.fit_button.disabled and dv.compare_button.disabled
    assert dv.fit() is None and "Upload a measured CSV first" in message(dv)


def test_compare_ranks_the_chosen_models_against_coaxial(ex, dv):
    dv.receive("good.csv", GOOD)
    dv.settings.compare_models = ["double-shearing", "revised-double-shearing"]
    c = dv.compare()
    assert c.models[0] == "revised-double-shearing" and set(c.models) == {
        "revised-double-shearing", "double-shearing", "coaxial"}
    table = dv.ranking.object
    for row in c.rows():
        assert f"{row['delta_aic']:.2f}" in table and f"{row['weight']:.3f}" in table
    assert "beats it" in table and "baseline" in table and "Akaike weight" in table
    body = table[table.index("<tbody>"):]
    ranked = [r["model"] for r in c.rows()]
    assert sorted(ranked, key=lambda m: body.index(rpam.MODELS[m].title + "<")) == ranked


def test_the_dropper_hands_on_the_file_that_just_arrived(dv):
    """As the flow upload: the dropper's value may keep the file before beside the new one."""
    got = []
    dv.receive = lambda name, data: got.append((name, data))
    first = "t_s,theta_T_deg\n0,1\n1,2\n"
    drop(dv.dropper, {"a.csv": first})
    assert got == [("a.csv", first.encode())]
    drop(dv.dropper, {"a.csv": first, "b.csv": b"x"})
    assert got[-1] == ("b.csv", b"x")
    drop(dv.dropper, {"a.csv": first})  # a file removed in the page: nothing new
    assert len(got) == 2


def test_the_model_choice_offers_the_parameters_the_model_has(dv):
    w = dv.widgets["free"]
    for model, free, offered in (("double-shearing", ["phi"], ["phi", "theta0", "chi"]),
                                 ("cosserat", ["phi"], ["phi", "chi"]), ("coaxial", [], []),
                                 ("revised-double-shearing", ["h"], ["h", "phi", "theta0", "chi"])):
        dv.settings.model = model
        assert dv.settings.free == free and list(w.options.values()) == offered


def test_release_drops_the_data_and_the_points(ex, dv):
    dv.receive("good.csv", GOOD)
    dv.fit()
    ex._release()
    assert dv.measured is None and dv.result is None
    assert len(ex.figures.src_theta_data.data["x"]) == 0


# --- the opening cost -----------------------------------------------------------------------
def _count(ex):
    from bokeh.document import Document

    doc = Document()
    doc.add_root(ex.__panel__().get_root(doc))
    return doc


def test_a_fresh_session_pays_only_for_the_tabs_shell(monkeypatch):
    """Opening a session costs the data tab its shell only (the tab and its column, empty
    with Panel's loading spinner, as every lazy tab); the view and the points' sources and
    glyphs are made when the tab is first shown and data first loaded."""
    from .test_document import MODEL_BUDGET

    ex = Explorer()
    doc = _count(ex)
    n = len(list(doc.models))
    names = {m.name for m in doc.models}
    assert "theta-data" not in names and "i-data" not in names and ex.data is None
    assert n <= MODEL_BUDGET, f"{n} Bokeh models in a fresh session (budget {MODEL_BUDGET})"
    monkeypatch.setattr(explorer_module, "LAZY_TABS", tuple(t for t in explorer_module.LAZY_TABS if t[1] != "data"))
    without = len(list(_count(Explorer()).models))
    assert n - without == 2
    monkeypatch.undo()
    # built and loaded: the sources come, named, and the document passes Bokeh's checks
    ex._tabs.active = [t[1] for t in explorer_module.LAZY_TABS].index("data") + 1
    assert ex.data is not None
    ex.data.receive("good.csv", GOOD)
    names = {m.name for m in doc.models}
    assert {"theta-data", "i-data"} <= names
    doc.validate()



def test_a_shipped_dem_run_loads_in_a_click_with_its_loading_from_the_file(ex, dv):
    """The Data tab lists rpam's shipped DEM runs (rpam.dataset_names); the button loads the
    chosen one as its file would upload: rpam.read_measured's arrays, the loading (flow and its
    parameters) from the file's metadata; an unknown name is one message, the data kept."""
    names = rpam.dataset_names()
    assert names and dv.dataset.options == names
    dv.dataset.value = "rpam-dense-a0.4"
    dv.dataset_button.clicks += 1
    want = rpam.load_dataset("rpam-dense-a0.4")
    m = dv.measured
    assert m is not None and dv.from_meta and m.n == want.n
    assert np.array_equal(m.t, want.t) and np.array_equal(m.theta_T, want.theta_T)
    assert m.loading["flow"] == "rpam" and m.loading == want.loading
    th = ex.figures.src_theta_data.data
    assert np.array_equal(th["x"], want.theta_D) and np.array_equal(th["y"], want.theta_T)
    assert "rpam-dense-a0.4.csv" in dv.info.object
    assert dv.load_dataset("no-such-run") is None
    assert "no-such-run" in dv.message.object and "rpam-dense-a0.4" in dv.message.object
    assert dv.measured is m  # the run loaded before is kept


def test_the_fit_says_when_its_residuals_are_correlated(ex, dv):
    """A fit whose residuals are correlated (a shipped DEM run: lag-1 autocorrelation 0.88)
    shows rpam's error model, rho, the effective sample size and rpam's one-line warning."""
    dv.load_dataset("rpam-dense-a0.4")
    dv.settings.model, dv.settings.free = "revised-double-shearing", ["h"]
    dv.fit()
    f = dv.result
    assert f is not None and f.errors == "ar1" and f.warning
    text = dv.fit_text.object
    assert "errors: AR(1), ρ = " + f"{f.rho:.3f}" in text
    assert f"effective sample size {f.n_effective:.0f} of {f.n}" in text
    assert html.escape(f.warning) in text
