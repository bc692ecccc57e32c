"""Results to pandas and xarray, and short HTML reprs for Jupyter.

pandas and xarray are optional (``pip install "rpam[data]"``): they are imported only when
one of these is called, and a clear message names the extra when one is missing. The column
names and units are those of rpam's CSV (``t_s``, ``theta_T_deg``, ...).
"""

from __future__ import annotations

import html
import importlib

import numpy as np

#: Units of the CSV columns, by column name (for xarray attributes).
UNITS = {"t_s": "s", "theta_D_deg": "deg", "theta_E_deg": "deg", "E_alpha": "1", "E_beta": "1",
         "theta_T_deg": "deg", "i_deg": "deg", "theta_T_lower_deg": "deg",
         "theta_T_upper_deg": "deg", "D_v_per_s": "1/s", "eps_v": "1"}


def need(module, what):
    """Import ``module`` for ``what``, or ImportError saying how to install it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise ImportError(f"{what} needs {module}: pip install \"rpam[data]\" (or pip install {module})") from None


def _plain(a):
    return np.ma.filled(np.ma.asarray(a, dtype=float), np.nan)


def result_to_pandas(r):
    pd = need("pandas", "Result.to_pandas()")
    df = pd.DataFrame({name: _plain(v) for name, v in r.columns().items()})
    df.attrs.update({k: v for k, v in r.metadata()})
    df.attrs["units"] = {c: UNITS.get(c, "") for c in df.columns}
    return df


def batch_to_xarray(b, vary=None):
    xr = need("xarray", "BatchResult.to_xarray()")
    from .result import PARAM_COLUMNS

    varied = b.varied()
    if vary is None:
        vary = varied[0] if len(varied) == 1 else None
    first = b[0]
    t = np.asarray(first.t)
    data_vars = {}
    for name in first.columns():
        if name == "t_s":
            continue
        stack = np.stack([_plain(r.columns()[name]) for r in b])
        data_vars[name] = ((vary or "set", "t_s"), stack, {"units": UNITS.get(name, "")})
    coords = {"t_s": ("t_s", t, {"units": "s"})}
    if vary is not None:
        key = PARAM_COLUMNS[vary][0]
        unit = key.rsplit("_", 1)[-1] if "_" in key else "1"
        coords[vary] = (vary, np.array([float(r.params[vary]) for r in b]), {"metadata_key": key, "units": unit})
    else:
        coords["set"] = ("set", np.arange(len(b)))
        for name in varied:
            coords[name] = ("set", np.array([r.params[name] for r in b], dtype=float))
    attrs = {k: v for k, v in first.metadata() if k not in ("command", "message")}
    for name in varied:
        attrs.pop(PARAM_COLUMNS[name][0], None)
    attrs["model"] = first.model
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)


def _fmt_params(p):
    keep = [(k, v) for k, v in p.items() if v is not None and k not in ("n_points",)]
    return ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in keep)


def result_html(r):
    """One short table: model, flow, parameters, a one-line summary."""
    if r.is_band:
        summary = f"band θ_T at t_end: [{float(r.theta_T_lower[-1]):.4g}, {float(r.theta_T_upper[-1]):.4g}]°"
    else:
        last = r.theta_T[-1]
        summary = ("θ_T(t_end) = no real solution" if np.ma.is_masked(last)
                   else f"θ_T(t_end) = {float(last):.6g}°, i = {float(r.i[-1]):.6g}°")
    rows = [("model", r.model), ("flow", r.flow), ("method", r.method), ("parameters", _fmt_params(r.params)),
            ("samples", f"{r.t.size} over 0–{float(r.t[-1]):g} s"), ("result", summary), ("message", r.message)]
    return _table("rpam.Result", rows)


def batch_html(b):
    varied = b.varied()
    rows = [("model", b.model), ("sets", str(len(b))), ("varied", ", ".join(varied) or "none"),
            ("fixed", _fmt_params({k: v for k, v in b[0].params.items() if k not in varied})),
            ("success", f"{sum(r.success for r in b)} of {len(b)}")]
    return _table("rpam.BatchResult", rows)


def lockmap_html(m):
    rows = [("grid", f"{m.a.size} × {m.b.size} over a ∈ [{float(m.a[0]):g}, {float(m.a[-1]):g}], "
                     f"b ∈ [{float(m.b[0]):g}, {float(m.b[-1]):g}]"),
            ("locked", f"{float(np.mean(np.asarray(m.rho) == 0)) * 100:.1f} % of the cells (ρ = 0)")]
    return _table("rpam.LockMap", rows)


def _table(title, rows):
    body = "".join(f"<tr><th style='text-align:left'>{html.escape(k)}</th><td style='text-align:left'>"
                   f"{html.escape(str(v))}</td></tr>" for k, v in rows)
    return f"<table><caption style='text-align:left'><b>{html.escape(title)}</b></caption>{body}</table>"
