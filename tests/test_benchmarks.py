"""The arithmetic of the benchmark scripts' verdicts (benchmarks/soak.py), which print the
figures the issues' targets are judged on."""

import importlib.util
import math
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _bench(name):
    """benchmarks/<name>.py as a module (the scripts are not a package)."""
    spec = importlib.util.spec_from_file_location(f"rpam_bench_{name}", ROOT / "benchmarks" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def soak():
    return _bench("soak")


def test_soak_slope_is_the_least_squares_growth_per_100_sessions(soak):
    line = [(n, 300.0 + 0.04 * n) for n in range(0, 401, 50)]  # 4 MB per 100, exactly
    k, se = soak.slope_per_100(line)
    assert k == pytest.approx(4.0) and se == pytest.approx(0.0, abs=1e-9)
    # one high reading at the end moves the two-point figure far more than the fit
    bumped = line[:-1] + [(400, line[-1][1] + 30.0)]
    k2, se2 = soak.slope_per_100(bumped)
    two_point = (bumped[-1][1] - bumped[0][1]) / 400 * 100
    assert two_point == pytest.approx(11.5) and 4.0 < k2 < two_point and se2 > 0
    assert math.isnan(soak.slope_per_100([(0, 1.0), (50, 2.0)])[1])  # no error from 2 readings
    assert math.isnan(soak.slope_per_100([(0, 1.0)])[0])


def test_soak_reads_the_servers_allocator_from_its_process(soak):
    assert soak.allocator(os.getpid()) == os.environ.get("PYTHONMALLOC", "pymalloc")
    assert soak.allocator(2 ** 22 + 12345) == "unknown"  # no such process


@pytest.fixture(scope="module")
def fuzz():
    return _bench("fuzz")


def test_fuzz_hunt_replays_a_seed_and_reports_a_failure(fuzz, monkeypatch):
    """benchmarks/fuzz.py: one seed gives the same cases twice (what --seed and
    RPAM_FUZZ_SEED promise), and a property that fails is reported with its seed."""
    seed, counts, _, failures = fuzz.run_seed(912758730, 0.01)
    assert seed == 912758730 and not failures
    assert sum(counts.values()) == 20 + 5 + 7
    assert fuzz.run_seed(912758730, 0.01)[1] == counts
    from tests import _fuzz

    def broken(case, count=None):
        raise AssertionError("planted")

    monkeypatch.setattr(_fuzz, "prop_cli", broken)
    _, _, _, failures = fuzz.run_seed(1, 0.01)
    assert [name for name, _ in failures] == ["cli"] and "planted" in failures[0][1]
    assert "Falsifying example" in failures[0][1]
    assert fuzz.fmt_counts({"solve returned": 3, "solve refused": 1}) == (
        "solve 3 returned / 1 refused, batch 0 returned / 0 refused, cli 0 returned / 0 refused")


def test_opening_baseline_is_a_bare_bokeh_page_the_protocol_client_reads():
    """benchmarks/opening.py's same-run baseline: the bare page is a slider and a figure
    (37 Bokeh models made by the script, 39 in the served document, as the 39 of issue 13's
    report), in which the protocol client finds the slider and the source it looks for."""
    pytest.importorskip("bokeh")
    from bokeh.document import Document
    from bokeh.io.doc import curdoc, set_curdoc

    opening = _bench("opening")
    doc, before = Document(), curdoc()
    set_curdoc(doc)
    try:
        exec(compile(opening.BARE_APP, "bare.py", "exec"), {})
    finally:
        set_curdoc(before)
    assert len(doc.models) == 37
    pulled = doc.to_json(deferred=False)
    slider, source = opening.wsclient.find_models(pulled)
    assert doc.get_model_by_id(slider).title == "phi" and doc.get_model_by_id(source).name == "theta-double-shearing"


def test_opening_floor_is_the_design_cards_minimum_in_plain_panel():
    """benchmarks/opening.py's second baseline, the stack's floor: five sliders made from the
    param parameters of the design card (φ, h, θ_T⁰, A, ω) and three figures with one line
    each, served by ``panel serve``; the protocol client finds its φ slider and the source."""
    pytest.importorskip("panel")
    import panel as pn
    from bokeh.document import Document

    opening = _bench("opening")
    script, served = opening.PANEL_APP.rsplit("\n", 2)[0], opening.PANEL_APP.rstrip().rsplit("\n", 1)[1]
    assert served == "Minimal().servable()"
    ns = {}
    exec(compile(script, "panel.py", "exec"), ns)
    app = ns["Minimal"]()
    assert [w.name for w in app.widgets] == ["φ [°]", "h [-]", "θ_T⁰ [°]", "A [1/s]", "ω [rad/s]"]
    assert all(isinstance(w, pn.widgets.FloatSlider) for w in app.widgets) and len(app.figures) == 3
    doc = Document()
    doc.add_root(app.__panel__().get_root(doc))
    slider, source = opening.wsclient.find_models(doc.to_json(deferred=False))
    assert doc.get_model_by_id(slider).title == "φ [°]"
    assert doc.get_model_by_id(source).name == "theta-double-shearing"
