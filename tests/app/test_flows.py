"""The explorer under every flow, without a server: the flow selector and each flow's
boxes, the table upload (hostile files give rpam's one line and keep the last good plots),
the flow in the link, and the element view under every flow."""

import os
import sys
from pathlib import Path
from urllib.parse import parse_qs

import numpy as np
import pytest

import rpam

APP = Path(__file__).resolve().parents[2] / "app"
sys.path.insert(0, str(APP))

pytest.importorskip("panel")
from rpam_explorer import Explorer, query  # noqa: E402
from .._dropper import drop  # noqa: E402
from ._helpers import drawn  # noqa: E402
from rpam_explorer.views.flow_controls import UPLOAD_MAX_BYTES, safe_name  # noqa: E402

HEADER = b"t_s,L11_per_s,L12_per_s,L21_per_s,L22_per_s\n"
MODELS = ["double-shearing", "revised-double-shearing", "coaxial"]


def table(rows):
    return HEADER + b"".join((",".join(repr(float(v)) for v in r) + "\n").encode() for r in rows)


SHEAR = table([(t, 0.0, 0.05, 0.0, 0.0) for t in np.linspace(0.0, 20.0, 41)])


@pytest.fixture
def ex():
    e = Explorer()
    e.state.models = list(MODELS)
    yield e
    e._release()


def shown(ex):
    return {k: m.object for k, m in ex.controls.messages.items() if m.visible}


def theta(ex, model):
    return np.asarray(ex.figures.src_theta[model].data["ys"][0], dtype=float)


FLOWS = {
    "simple-shear": dict(gamma_dot=0.05),
    "pure-shear": dict(rate=0.02, angle=15.0),
    "cyclic-simple-shear": dict(gamma_amplitude=0.05, gamma_dot=0.01, shape="sine"),
}


@pytest.mark.parametrize("flow", sorted(FLOWS))
def test_each_flow_plots_rpams_solution_and_its_strain_path(ex, flow):
    kw = FLOWS[flow]
    ex.state.param.update(flow=flow, **kw)
    assert not shown(ex)
    want = rpam.explore(MODELS, flow=flow, phi=35.0, h=2.0, **kw)
    for m in MODELS:
        r = want.result(m)  # thinned for display (thinning.py)
        assert np.array_equal(theta(ex, m), drawn(r.theta_D, r.theta_T)[1], equal_nan=True)
    assert np.array_equal(ex.figures.src_E.data["x"], want.flow.E_alpha)
    assert np.array_equal(ex.figures.src_E.data["y"], want.flow.E_beta)
    assert flow.replace("-", " ") in ex.figures.strain.title.text
    # the flow's own boxes are shown, the RPAM field's are folded away, π multiples too
    w = ex.controls.widgets
    for name in kw:
        assert w[name].visible
    assert not w["A"].visible and not w["omega"].visible
    assert ex.controls.pi_text["A"].object == ""
    # and back to the paper's field
    ex.state.flow = "rpam"
    assert w["A"].visible and not ex.controls.flow.area.visible
    assert ex.controls.pi_text["A"].object == "<p>= 0.04π 1/s</p>"


def test_the_flow_and_its_parameters_go_in_the_link_and_back():
    a = Explorer()
    a.state.param.update(flow="cyclic-simple-shear", gamma_amplitude=0.02, gamma_dot=0.004, shape="sine",
                         t_end=30.0)
    search = query.write(a.settings())
    assert "flow=cyclic-simple-shear" in search and "gamma_amplitude=0.02" in search and "shape=sine" in search
    args = {k: [v.encode() for v in vs] for k, vs in parse_qs(search[1:]).items()}
    b = Explorer(session_args=args)
    assert b.settings() == a.settings() and not shown(b)
    assert b.view.params["flow"] == "cyclic-simple-shear" and b.view.params["gamma_amplitude"] == 0.02
    assert b.controls.widgets["gamma_amplitude"].visible


@pytest.mark.parametrize("args, control, text", [
    ({"flow": [b"table"]}, "flow", "a link cannot carry the file"),
    ({"flow": [b"sideways"]}, "flow", "not one of rpam"),
    ({"flow": [b"pure-shear"], "rate": [b"-1"]}, "rate", "0 < rate <= 100"),
    ({"flow": [b"cyclic-simple-shear"], "shape": [b"square"]}, "shape", "not one of triangle"),
    ({"flow": [b"simple-shear"], "gamma_dot": [b"nan"]}, "gamma_dot", "not a finite number"),
])
def test_a_bad_flow_in_a_link_falls_back_with_a_message(args, control, text):
    b = Explorer(session_args=args)
    assert b.view is not None
    msgs = shown(b)
    assert control in msgs and text in msgs[control], msgs


def test_a_duration_by_rotation_becomes_seconds_when_the_flow_changes(ex):
    ex.state.param.update(duration="rotation", rotation=180.0)
    assert ex.view.params["t_end"] == pytest.approx(10.0)
    ex.state.param.update(flow="pure-shear", rate=0.02)
    assert ex.state.duration == "t_end" and ex.state.t_end == pytest.approx(10.0)
    assert ex.view.params["flow"] == "pure-shear" and not shown(ex)


def test_an_uploaded_table_is_solved_and_removed_with_the_session(ex):
    ex.state.flow = "table"
    assert "a link cannot carry the file" in shown(ex)["flow_file"]
    path = ex.controls.flow.receive("../../etc/my shear.csv", SHEAR)
    assert os.path.basename(path) == "my_shear.csv" and os.path.isfile(path)
    assert not shown(ex)
    want = rpam.explore(MODELS, flow="simple-shear", gamma_dot=0.05, phi=35.0, h=2.0)
    for m in MODELS:
        r = want.result(m)
        assert np.allclose(theta(ex, m), drawn(r.theta_D, r.theta_T)[1], atol=1e-8)
    assert ex.view.params["flow_file_sha256"] == rpam.read_table(path).sha256
    assert "flow_file" not in query.write(ex.settings())  # the link holds no file
    csv = ex.csv_text("double-shearing")
    assert "flow_file_sha256" in csv or rpam.read_table(path).sha256 in csv
    d = os.path.dirname(os.path.dirname(path))
    ex._release()
    assert not os.path.exists(d)


def _nan_row():
    rows = [(t, 0.0, 0.05, 0.0, 0.0) for t in np.linspace(0.0, 20.0, 41)]
    rows[2] = (rows[2][0], float("nan"), 0.05, 0.0, 0.0)
    return table(rows)


HOSTILE = {
    "text": (b"hello, this is not a table\n", "the header"),
    "nan": (_nan_row(), "row 3 (line 4): L11_per_s = nan"),
    "decreasing": (table([(0, 0, 0.05, 0, 0), (2, 0, 0.05, 0, 0), (1, 0, 0.05, 0, 0)]), "strictly increasing"),
    "binary": (b"\x89PNG\r\n\x1a\n\0\0\0IHDR", "not binary"),
    "not isochoric": (table([(0, 0.01, 0, 0, 0), (20, 0.01, 0, 0, 0)]), "isochoric"),
    "one row": (table([(0, 0, 0.05, 0, 0)]), "at least 2 rows"),
    "late start": (table([(1, 0, 0.05, 0, 0), (20, 0, 0.05, 0, 0)]), "t_s starting at 0"),
    "too short": (table([(0, 0, 0.05, 0, 0), (5, 0, 0.05, 0, 0)]), "t_end <= 5.0 s"),
    "huge rate": (table([(0, 0, 500, 0, 0), (20, 0, 500, 0, 0)]), "|L_ij| <= 100"),
}


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_a_hostile_table_gives_one_line_and_keeps_the_last_good_plots(ex, case):
    payload, text = HOSTILE[case]
    ex.controls.flow.receive("good.csv", SHEAR)
    good = {m: theta(ex, m).copy() for m in MODELS}
    ex.controls.flow.receive(f"{case}.csv", payload)
    control = "t_end" if case == "too short" else "flow_file"  # the table's span bounds t_end
    msg = shown(ex)[control]
    assert text in msg and "\n" not in msg, msg
    assert f"{safe_name(case + '.csv')!r}" in msg and "rpam-session" not in msg  # the name the user gave
    for m in MODELS:
        assert np.array_equal(theta(ex, m), good[m], equal_nan=True)
    # a good table again: solved, the message gone
    ex.controls.flow.receive("good.csv", SHEAR)
    assert not shown(ex)


@pytest.mark.parametrize("size", [UPLOAD_MAX_BYTES + 1, 50 * 10**6])
def test_an_upload_over_the_cap_is_refused_before_it_is_written(ex, size):
    """The browser refuses it first (tests/browser/test_flows.py); the server checks again.
    10**7 rows of a table are at least 100 MB, so they meet this cap first."""
    ex.controls.flow.receive("good.csv", SHEAR)
    good = theta(ex, "double-shearing").copy()
    n_files = len(ex.controls.flow._uploads)
    assert ex.controls.flow.receive("big.csv", b"#" * size) is None
    assert "more than the 5 MB" in shown(ex)["flow_file"]
    assert len(ex.controls.flow._uploads) == n_files
    assert np.array_equal(theta(ex, "double-shearing"), good)


def test_a_dilatant_model_takes_a_table_with_a_trace(ex):
    """chi > 0: the flow may change volume (the dilatant models); the incompressible ones
    are refused such a table with rpam's message."""
    dil = table([(0, 0.002, 0.05, 0, 0), (20, 0.002, 0.05, 0, 0)])
    ex.controls.flow.receive("dilating.csv", dil)
    assert "isochoric" in shown(ex)["flow_file"]
    ex.state.param.update(models=["double-shearing"], chi=5.0)
    assert not shown(ex)
    r = ex.view.result("double-shearing")
    assert r.eps_v is not None and ex.curves.volume is not None
    ex.state.models = ["double-shearing", "coaxial"]  # coaxial is incompressible: a note, not drawn
    assert "Coaxial: not drawn: the table changes volume" in ex.curves.notes.object
    assert list(ex.view.curves) == ["double-shearing"]


def test_only_the_upload_is_kept_few_at_a_time(ex):
    paths = [ex.controls.flow.receive(f"t{k}.csv", SHEAR) for k in range(5)]
    assert [os.path.exists(p) for p in paths] == [False, False, True, True, True]


@pytest.mark.parametrize("flow", sorted(FLOWS) + ["table"])
def test_the_element_view_works_with_every_flow(ex, flow):
    el = ex.build("element")
    if flow == "table":
        ex.controls.flow.receive("shear.csv", SHEAR)
    else:
        ex.state.param.update(flow=flow, **FLOWS[flow])
    assert not shown(ex)
    fr = el._frames
    r = ex.view.result("double-shearing")
    assert r.flow == flow
    # the element's last frame is rpam's F(t_end) applied to the square
    F = rpam.deformation_gradient(r, fr.t)
    Fe = np.array([[F.F11[-1], F.F12[-1]], [F.F21[-1], F.F22[-1]]])
    want = Fe @ np.asarray(rpam.SQUARE, dtype=float)
    assert np.allclose(fr.square_x[-1], want[0], atol=1e-9) and np.allclose(fr.square_y[-1], want[1], atol=1e-9)
    assert np.allclose(F.F11 * F.F22 - F.F12 * F.F21, 1.0, atol=1e-9)  # isochoric flows


@pytest.mark.parametrize("flow", sorted(FLOWS) + ["table"])
def test_the_gif_worker_solves_what_is_shown_under_every_flow(ex, flow):
    from rpam_explorer.views import gif

    if flow == "table":
        ex.controls.flow.receive("shear.csv", SHEAR)
    else:
        ex.state.param.update(flow=flow, **FLOWS[flow])
    for m, kw in gif.solve_settings(ex.view).items():
        again, shown_r = rpam.solve(m, **kw), ex.view.result(m)
        assert again.flow == flow
        assert np.array_equal(again.theta_T.filled(np.nan), shown_r.theta_T.filled(np.nan), equal_nan=True)


from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_VALUE = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                   st.sampled_from(["", "x", "-0", "1e-320", "1e308", "0.05", "0.01"]))


@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(flow=st.sampled_from(["rpam", "simple-shear", "pure-shear", "cyclic-simple-shear", "table", "zzz"]),
       values=st.fixed_dictionaries({k: _VALUE for k in ("gamma_dot", "rate", "angle", "gamma_amplitude", "t_end")}),
       shape=st.sampled_from(["triangle", "sine", "square", ""]))
def test_any_flow_link_opens_a_view_with_messages_never_a_traceback(flow, values, shape):
    """Deterministic (derandomize): the same examples in every run. Whatever the link holds,
    the session opens with a solved view, and every bad value is a message."""
    args = {"flow": [flow.encode()], "shape": [shape.encode()], **{k: [v.encode()] for k, v in values.items()}}
    b = Explorer(session_args=args)
    assert b.view is not None
    for r in b.view.curves.values():
        for res in r:
            assert np.all(np.isfinite(np.ma.compressed(res.theta_T))) if res.theta_T is not None else True


def test_the_dropper_hands_on_the_file_that_just_arrived(ex):
    """The page's dropper may keep the previous file in its value beside the new one (and
    gives text files as text): the new one is solved."""
    fc = ex.controls.flow
    fc.build()
    first = SHEAR.decode()
    drop(fc.dropper, {"a.csv": first})
    assert os.path.basename(ex.state.flow_file) == "a.csv" and not shown(ex)
    drop(fc.dropper, {"a.csv": first, "b.csv": "t_s,L11_per_s\n"})
    assert os.path.basename(ex.state.flow_file) == "b.csv" and "the header" in shown(ex)["flow_file"]
    again = SHEAR.decode()  # the same name again, a new upload
    drop(fc.dropper, {"a.csv": again, "b.csv": "t_s,L11_per_s\n"})
    assert os.path.basename(ex.state.flow_file) == "a.csv" and not shown(ex)
    n = len(fc._uploads)
    drop(fc.dropper, {"a.csv": again})  # a file removed in the page: nothing new
    assert len(fc._uploads) == n

