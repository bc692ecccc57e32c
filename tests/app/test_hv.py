"""The HoloViews face of rpam's results (app/rpam_explorer/hv.py): every element's data are
rpam's arrays exactly, every axis is labelled with its unit, the band's edges are the
free-rotating solve's, the lock map's image has the map's grid and values; each renders
with the bokeh backend, composes with * and +, and goes through pn.bind; and HoloViews is
loaded only where this face is imported."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import rpam

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "app"))
hv = pytest.importorskip("holoviews")
pytest.importorskip("bokeh")
from rpam_explorer import hv as rhv  # noqa: E402

N = 401  # samples per solve: small, the arrays are compared whole


@pytest.fixture(scope="module")
def revised():
    return rpam.solve("revised-double-shearing", phi=35, h=2, n_points=N)


@pytest.fixture(scope="module")
def band():
    return rpam.solve("free-rotating", phi=35, n_points=N)


@pytest.fixture(scope="module")
def cosserat():
    r = rpam.solve("cosserat", phi=35, n_points=N)  # no real solution in places beyond 30 deg
    assert not r.valid.all() and r.valid.any()
    return r


@pytest.fixture(scope="module")
def lmap():
    return rpam.lock_map((-3.0, 3.0), (0.0, 1.5), n=(31, 16))


def _equal(got, want):
    """Exactly equal, NaN where rpam's array is masked."""
    want = np.ma.filled(np.ma.asarray(want, dtype=float), np.nan)
    np.testing.assert_array_equal(np.asarray(got, dtype=float), want)


def _parts(overlay):
    return {type(el).__name__: el for el in overlay}


def _labels(el):
    return [d.pprint_label for d in el.kdims + el.vdims]


def _figure(el):
    """The bokeh model of ``el`` (a figure, or a grid of them for a layout), without a browser."""
    return hv.render(el, backend="bokeh")


def _sources(model):
    from bokeh.models import ColumnDataSource

    return [m for m in model.references() if isinstance(m, ColumnDataSource)]


# --- theta_T against theta_D -----------------------------------------------------------------
def test_theta_T_curve_is_rpams_arrays_over_the_band(revised, band):
    ov = rhv.theta_T_curve(revised)
    parts = _parts(ov)
    assert set(parts) == {"Area", "Curve"}
    curve, area = parts["Curve"], parts["Area"]
    _equal(curve.dimension_values("theta_D"), revised.theta_D)
    _equal(curve.dimension_values("theta_T"), revised.theta_T)
    assert _labels(curve) == ["θ_D [deg]", "θ_T [deg]"]
    assert curve.label == rpam.MODELS["revised-double-shearing"].title
    # the band: a free-rotating solve of the same flow and samples, its edges as rpam gives them
    _equal(area.dimension_values("theta_D"), band.theta_D)
    _equal(area.dimension_values("theta_T_lower"), band.theta_T_lower)
    _equal(area.dimension_values("theta_T_upper"), band.theta_T_upper)
    _equal(area.dimension_values("theta_D"), revised.theta_D)
    assert _labels(area)[0] == "θ_D [deg]" and _labels(area)[1] == "θ_T [deg]"
    assert "φ = 35 deg" in area.label
    # the edges are theta_D -/+ phi/2 (eq 23): the band drawn is the one of the paper
    np.testing.assert_allclose(area.dimension_values("theta_D") - area.dimension_values("theta_T_lower"),
                               17.5, atol=1e-12)
    fig = _figure(ov)
    assert fig.xaxis[0].axis_label == "θ_D [deg]" and fig.yaxis[0].axis_label == "θ_T [deg]"
    src = [s for s in _sources(fig) if "theta_T" in s.data]
    assert len(src) == 1
    _equal(src[0].data["theta_T"], revised.theta_T)


def test_masked_samples_are_gaps(cosserat):
    ov = rhv.theta_T_curve(cosserat, band=False)
    (curve,) = list(ov)
    got = curve.dimension_values("theta_T")
    np.testing.assert_array_equal(np.isnan(got), ~cosserat.valid)
    _equal(got, cosserat.theta_T)
    _equal(_parts(rhv.i_curve(cosserat, band=False))["Curve"].dimension_values("i"), cosserat.i)
    _figure(ov)


def test_a_band_result_is_drawn_as_its_band(band):
    ov = rhv.theta_T_curve(band)
    (area,) = list(ov)
    _equal(area.dimension_values("theta_T_lower"), band.theta_T_lower)
    _equal(area.dimension_values("theta_T_upper"), band.theta_T_upper)
    (iarea,) = list(rhv.i_curve(band, x="theta_D"))
    lo, hi = rpam.band_deviation(band)
    _equal(iarea.dimension_values("i_lower"), lo)
    _equal(iarea.dimension_values("i_upper"), hi)
    _figure(ov)


def test_band_given_or_turned_off(revised):
    other = rpam.solve("free-rotating", phi=20, n_points=N)
    (area,) = [el for el in rhv.theta_T_curve(revised, band=other) if isinstance(el, hv.Area)]
    _equal(area.dimension_values("theta_T_upper"), other.theta_T_upper)
    assert [type(el).__name__ for el in rhv.theta_T_curve(revised, band=False)] == ["Curve"]
    # a model without phi has no band of its own
    assert [type(el).__name__ for el in rhv.theta_T_curve(rpam.solve("coaxial", n_points=N))] == ["Curve"]
    with pytest.raises(TypeError, match=r"^band: expected a free-rotating rpam.Result .* got model 'coaxial'$"):
        rhv.theta_T_curve(revised, band=rpam.solve("coaxial", n_points=N))


def test_the_band_follows_the_flow():
    r = rpam.solve("double-shearing", phi=30, flow="simple-shear", gamma_dot=0.5, t_end=10, n_points=N)
    b = rpam.solve("free-rotating", phi=30, flow="simple-shear", gamma_dot=0.5, t_end=10, n_points=N)
    area = _parts(rhv.theta_T_curve(r))["Area"]
    _equal(area.dimension_values("theta_T_lower"), b.theta_T_lower)
    _equal(area.dimension_values("theta_D"), r.theta_D)


# --- i against t or theta_D --------------------------------------------------------------------
@pytest.mark.parametrize("x, label", [("t", "t [s]"), ("theta_D", "θ_D [deg]")])
def test_i_curve_against_t_or_theta_D(revised, band, x, label):
    ov = rhv.i_curve(revised, x=x)
    parts = _parts(ov)
    curve, area = parts["Curve"], parts["Area"]
    _equal(curve.dimension_values(x), getattr(revised, x))
    _equal(curve.dimension_values("i"), revised.i)
    assert _labels(curve) == [label, "i = θ_D − θ_T [deg]"]
    lo, hi = rpam.band_deviation(band)
    _equal(area.dimension_values(x), getattr(band, x))
    _equal(area.dimension_values("i_lower"), lo)
    _equal(area.dimension_values("i_upper"), hi)
    np.testing.assert_allclose(area.dimension_values("i_lower"), -17.5, atol=1e-12)  # -phi/2
    np.testing.assert_allclose(area.dimension_values("i_upper"), 17.5, atol=1e-12)
    fig = _figure(ov)
    assert fig.xaxis[0].axis_label == label and fig.yaxis[0].axis_label == "i = θ_D − θ_T [deg]"


# --- the strain path ---------------------------------------------------------------------------
def test_strain_path_is_the_results_E_and_D(revised):
    E = rhv.strain_path(revised)
    _equal(E.dimension_values("E_alpha"), revised.E_alpha)
    _equal(E.dimension_values("E_beta"), revised.E_beta)
    assert _labels(E) == ["E_α [-]", "E_β [-]"]
    D = rhv.strain_path(revised, rate=True)
    _equal(D.dimension_values("D_alpha"), revised.D_alpha)
    _equal(D.dimension_values("D_beta"), revised.D_beta)
    assert _labels(D) == ["D_α [1/s]", "D_β [1/s]"]
    fig = _figure(E)
    assert fig.xaxis[0].axis_label == "E_α [-]" and fig.yaxis[0].axis_label == "E_β [-]"


# --- batches -----------------------------------------------------------------------------------
def test_a_batch_is_one_curve_per_member_keyed_by_the_varied_parameter():
    hs = [1.0, 2.0, 4.0]
    batch = rpam.solve_batch("revised-double-shearing", phi=35, h=hs, n_points=N)
    band = rpam.solve("free-rotating", phi=35, n_points=N)
    ov = rhv.theta_T_curve(batch)
    parts = _parts(ov)
    nd = parts["NdOverlay"]
    assert nd.kdims[0].name == "h" and nd.kdims[0].pprint_label == "h [-]"
    assert list(nd.keys()) == hs
    for k, h in enumerate(hs):
        _equal(nd[h].dimension_values("theta_T"), batch[k].theta_T)
        _equal(nd[h].dimension_values("theta_D"), batch[k].theta_D)
    # phi is fixed: one band, not one per curve
    _equal(parts["Area"].dimension_values("theta_T_lower"), band.theta_T_lower)
    ii = _parts(rhv.i_curve(batch, x="theta_D"))["NdOverlay"]
    for k, h in enumerate(hs):
        _equal(ii[h].dimension_values("i"), batch.i[k])
    sp = rhv.strain_path(batch)
    assert list(sp.keys()) == hs
    _equal(sp[2.0].dimension_values("E_beta"), batch[1].E_beta)
    fig = _figure(ov)
    legend = [item.label.value for lg in fig.legend for item in lg.items]
    assert legend[-3:] == ["h = 1", "h = 2", "h = 4"]


def test_a_batch_over_phi_has_one_band_per_phi():
    phis = [20.0, 35.0]
    batch = rpam.solve_batch("double-shearing", phi=phis, n_points=N)
    ov = rhv.i_curve(batch)
    bands, curves = list(ov)
    assert list(bands.keys()) == phis and list(curves.keys()) == phis
    for k, phi in enumerate(phis):
        lo, hi = rpam.band_deviation(rpam.solve("free-rotating", phi=phi, n_points=N))
        _equal(bands[phi].dimension_values("i_lower"), lo)
        _equal(bands[phi].dimension_values("i_upper"), hi)
        _equal(curves[phi].dimension_values("i"), batch[k].i)
    assert curves.kdims[0].pprint_label == "φ [deg]"
    fig = _figure(ov)
    assert {item.label.value for lg in fig.legend for item in lg.items} == {"φ = 20 deg", "φ = 35 deg"}
    # a free-rotating batch: its own bands
    fr = rpam.solve_batch("free-rotating", phi=phis, n_points=N)
    (nd,) = list(rhv.theta_T_curve(fr))
    _equal(nd[35.0].dimension_values("theta_T_upper"), fr[1].theta_T_upper)


def test_a_batch_varying_two_parameters_needs_vary():
    batch = rpam.solve_batch("revised-double-shearing", phi=[30, 35], h=[1.0, 2.0], n_points=N)
    with pytest.raises(ValueError, match=r"^vary: more than one parameter differs .*phi, h"):
        rhv.theta_T_curve(batch)
    nd = _parts(rhv.theta_T_curve(batch, vary="h", band=False))["NdOverlay"]
    assert list(nd.keys()) == [1.0, 2.0]


# --- the lock map ------------------------------------------------------------------------------
def test_lock_map_image_has_the_maps_grid_and_values(lmap):
    img = rhv.lock_map_image(lmap)
    assert isinstance(img, hv.Image)
    assert _labels(img) == ["a [-]", "b = A/ω [-]", "ρ [-]"]
    np.testing.assert_array_equal(img.dimension_values("a", expanded=False), lmap.a)
    np.testing.assert_array_equal(img.dimension_values("b", expanded=False), lmap.b)
    np.testing.assert_array_equal(img.dimension_values("rho", flat=False), lmap.rho)
    da, db = lmap.a[1] - lmap.a[0], lmap.b[1] - lmap.b[0]
    np.testing.assert_allclose(img.bounds.lbrt(), (lmap.a[0] - da / 2, lmap.b[0] - db / 2,
                                                   lmap.a[-1] + da / 2, lmap.b[-1] + db / 2), rtol=0, atol=1e-12)
    # cell [j, k] is (a[k], b[j])
    j, k = 3, 20
    assert img[float(lmap.a[k]), float(lmap.b[j])] == lmap.rho[j, k]
    mi = rhv.lock_map_image(lmap, value="mean_i_locked")
    got = mi.dimension_values("mean_i_locked", flat=False)
    np.testing.assert_array_equal(got, lmap.mean_i_locked)  # NaN in the slipping cells
    assert mi.vdims[0].pprint_label == "mean i, locked cells [deg]"
    paths = rhv.lock_boundary_curves(lmap)
    (pa, pb) = list(paths)
    _equal(pa.dimension_values("a"), lmap.a_c)
    _equal(pb.dimension_values("a"), -lmap.a_c)
    _equal(pa.dimension_values("b"), lmap.b)
    fig = _figure(img * paths)
    assert fig.xaxis[0].axis_label == "a [-]" and fig.yaxis[0].axis_label == "b = A/ω [-]"
    (src,) = [s for s in _sources(fig) if "image" in s.data]
    np.testing.assert_array_equal(src.data["image"][0], lmap.rho)


# --- bad arguments -----------------------------------------------------------------------------
@pytest.mark.parametrize("fn, name", [(rhv.theta_T_curve, "result"), (rhv.i_curve, "result"),
                                      (rhv.strain_path, "result"), (rhv.lock_map_image, "lock_map"),
                                      (rhv.lock_boundary_curves, "lock_map")])
def test_not_a_result_is_a_one_line_type_error(fn, name):
    with pytest.raises(TypeError) as e:
        fn({"theta_T": [1, 2]})
    msg = str(e.value)
    assert msg.startswith(f"{name}: expected an rpam.") and "got dict" in msg and "\n" not in msg


def test_a_result_is_not_a_lock_map(revised, lmap):
    with pytest.raises(TypeError, match=r"^lock_map: expected an rpam.LockMap .*got Result"):
        rhv.lock_map_image(revised)
    with pytest.raises(TypeError, match=r"^result: expected an rpam.Result or rpam.BatchResult .*got LockMap"):
        rhv.theta_T_curve(lmap)


def test_bad_choices_name_the_parameter_and_the_allowed_values(revised, lmap):
    with pytest.raises(ValueError, match=r"^x: 'theta_T' is not allowed; one of 't', 'theta_D'$"):
        rhv.i_curve(revised, x="theta_T")
    with pytest.raises(ValueError, match=r"^value: 'locked' is not allowed; one of 'rho', "):
        rhv.lock_map_image(lmap, value="locked")


# --- composition, pn.bind ----------------------------------------------------------------------
def test_elements_compose_with_star_and_plus(revised, band, lmap):
    other = rpam.solve("double-shearing", phi=35, n_points=N)
    both = rhv.theta_T_curve(revised) * rhv.theta_T_curve(other, band=False)
    assert isinstance(both, hv.Overlay) and len(both) == 3
    curves = [el for el in both if type(el) is hv.Curve]  # (an hv.Area is an hv.Curve too)
    _equal(curves[1].dimension_values("theta_T"), other.theta_T)
    layout = both + rhv.i_curve(revised) + rhv.strain_path(revised) + rhv.lock_map_image(lmap)
    assert isinstance(layout, hv.Layout) and len(layout) == 4
    grid = _figure(layout.cols(2))
    srcs = _sources(grid)
    for want in (revised.theta_T, other.theta_T):
        assert any("theta_T" in s.data and np.array_equal(np.asarray(s.data["theta_T"], float),
                                                          np.ma.filled(want, np.nan), equal_nan=True)
                   for s in srcs)
    assert any("image" in s.data for s in srcs)


def test_a_function_of_phi_goes_through_pn_bind():
    pn = pytest.importorskip("panel")
    slider = pn.widgets.FloatSlider(start=20.0, end=40.0, value=35.0)  # (no name: label is Panel 1.9s)

    def view(phi):
        return rhv.theta_T_curve(rpam.solve("double-shearing", phi=phi, n_points=N))

    pane = pn.panel(pn.bind(view, phi=slider))
    root = pane.get_root()

    def drawn():
        return [np.asarray(s.data["theta_T"], float) for s in _sources(root) if "theta_T" in s.data]

    def solved(phi):
        return np.ma.filled(rpam.solve("double-shearing", phi=phi, n_points=N).theta_T, np.nan)

    assert any(np.array_equal(d, solved(35.0), equal_nan=True) for d in drawn())
    slider.value = 25.0
    got = drawn()
    assert any(np.array_equal(d, solved(25.0), equal_nan=True) for d in got)
    assert not any(np.array_equal(d, solved(35.0), equal_nan=True) for d in got)


# --- HoloViews is loaded only by this face -----------------------------------------------------
def test_holoviews_is_imported_only_with_the_face():
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "app"), str(ROOT)]))
    code = ("import sys\nimport rpam\nimport rpam_explorer\n"
            "print('holoviews' in sys.modules)\n"
            "import rpam_explorer.hv\nprint('holoviews' in sys.modules)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["False", "True"]
