"""Results to pandas and xarray (the optional extra [data]) and the short HTML reprs."""

import builtins
import math

import numpy as np
import pytest

import rpam

pd = pytest.importorskip("pandas")
xr = pytest.importorskip("xarray")


def test_result_to_pandas_has_the_csv_columns_and_the_metadata():
    r = rpam.solve("cosserat", phi=35.0)  # masked samples
    df = r.to_pandas()
    assert list(df.columns) == list(r.columns())
    np.testing.assert_array_equal(df["t_s"].to_numpy(), r.t)
    th = df["theta_T_deg"].to_numpy()
    mask = np.ma.getmaskarray(r.theta_T)
    assert np.isnan(th[mask]).all() and np.array_equal(th[~mask], r.theta_T.data[~mask])
    meta, cols = rpam.read_csv(r.to_csv())
    assert df.attrs["model"] == "cosserat" and float(df.attrs["phi_deg"]) == meta["phi_deg"] == 35.0
    assert df.attrs["units"]["theta_T_deg"] == "deg" and df.attrs["units"]["t_s"] == "s"
    d = rpam.solve("revised-double-shearing", phi=35.0, h=2.0, chi=5.0).to_pandas()
    assert d.attrs["units"]["eps_v"] == "1" and d["eps_v"].iloc[-1] == pytest.approx(0.38825, abs=1e-5)


def test_batch_to_xarray_has_the_varied_parameter_and_t_as_dimensions():
    b = rpam.solve_batch("revised-double-shearing", phi=35.0, h=[1.0, 2.0, 4.0])
    ds = b.to_xarray()
    assert ds["theta_T_deg"].dims == ("h", "t_s") and ds["theta_T_deg"].attrs["units"] == "deg"
    np.testing.assert_array_equal(ds["h"].values, [1.0, 2.0, 4.0])
    np.testing.assert_array_equal(ds["theta_T_deg"].sel(h=2.0).values, np.asarray(b[1].theta_T))
    assert ds["t_s"].attrs["units"] == "s" and ds.attrs["phi_deg"] == "35.0" and "h" not in ds.attrs
    two = rpam.solve_batch("double-shearing", phi=[20.0, 30.0], theta0=[[0.0], [45.0]])
    ds2 = two.to_xarray()
    assert ds2["theta_T_deg"].dims == ("set", "t_s") and set(two.varied()) <= set(ds2.coords)


def test_missing_extra_names_it(monkeypatch):
    real = builtins.__import__

    def no_pandas(name, *a, **k):
        if name == "pandas":
            raise ImportError("no pandas here")
        return real(name, *a, **k)

    import sys
    monkeypatch.delitem(sys.modules, "pandas", raising=False)
    monkeypatch.setattr(builtins, "__import__", no_pandas)
    with pytest.raises(ImportError, match=r'rpam\[data\]'):
        rpam.solve("coaxial").to_pandas()


def test_html_reprs_are_short_and_say_what_was_solved():
    r = rpam.solve("double-shearing", phi=35.0)
    h = r._repr_html_()
    assert "double-shearing" in h and "phi = 35" in h and f"{float(r.theta_T[-1]):.6g}" in h and len(h) < 2000
    b = rpam.solve_batch("revised-double-shearing", phi=35.0, h=[1.0, 2.0])
    assert "2 of 2" in b._repr_html_() and "h" in b._repr_html_()
    band = rpam.solve("free-rotating", phi=35.0)._repr_html_()
    assert "band" in band
    m = rpam.lock_map((-2, 2), (0, 1), n=11)
    assert "11 × 11" in m._repr_html_()
    assert math.isfinite(float(np.asarray(m.rho).mean()))
