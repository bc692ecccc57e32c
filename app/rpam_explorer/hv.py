"""HoloViews elements of rpam's results: the notebook face of :func:`rpam.solve`,
:func:`rpam.solve_batch` and :func:`rpam.lock_map`.

One plain function per picture; each returns a HoloViews element (or an overlay of them)
whose data are rpam's arrays as rpam gives them (angles in degrees, times in seconds),
every axis labelled with its unit. They compose with ``*`` and ``+``, and a function of
the parameters that returns one of them goes through ``pn.bind`` into a live Panel view::

    import holoviews as hv
    import rpam
    from rpam_explorer import hv as rhv

    hv.extension("bokeh")
    r = rpam.solve("revised-double-shearing", phi=35, h=2)
    rhv.theta_T_curve(r) + rhv.i_curve(r) + rhv.strain_path(r)

This module imports HoloViews; nothing else in rpam or rpam_explorer imports it, so
HoloViews is loaded only where this face is used. No number is computed here: the
free-rotating band comes from a free-rotating solve by rpam (its ``theta_T_lower`` and
``theta_T_upper``, and :func:`rpam.band_deviation` for the bounds of i).
"""

from __future__ import annotations

import numpy as np
import holoviews as hv

import rpam

__all__ = ["theta_T_curve", "i_curve", "strain_path", "lock_map_image", "lock_boundary_curves"]

# --- dimensions: the paper's names, each label with its unit ---------------------------------
_DIMS = {
    "t": "t [s]",
    "theta_D": "θ_D [deg]",
    "theta_T": "θ_T [deg]",
    # the band's lower edges are labelled as the quantity: the overlay's axis takes its label
    "theta_T_lower": "θ_T [deg]",
    "theta_T_upper": "θ_T upper [deg]",
    "i": "i = θ_D − θ_T [deg]",
    "i_lower": "i = θ_D − θ_T [deg]",
    "i_upper": "i upper [deg]",
    "E_alpha": "E_α [-]",
    "E_beta": "E_β [-]",
    "D_alpha": "D_α [1/s]",
    "D_beta": "D_β [1/s]",
    "a": "a [-]",
    "b": "b = A/ω [-]",
    "rho": "ρ [-]",
    "rho_err": "ρ error [-]",
    "mean_i": "mean i [deg]",
    "mean_i_err": "mean i error [deg]",
    "mean_i_locked": "mean i, locked cells [deg]",
}
#: The parameters a batch may vary (rpam.Result's params): symbol and unit.
_PARAMS = {
    "phi": ("φ", "deg"), "h": ("h", "-"), "theta0": ("θ_T⁰", "deg"), "A": ("A", "1/s"),
    "omega": ("ω", "rad/s"), "gamma_dot": ("γ̇", "1/s"), "rate": ("rate", "1/s"),
    "angle": ("angle", "deg"), "gamma_amplitude": ("γ amplitude", "-"), "t_end": ("t_end", "s"),
    "n_points": ("n_points", "-"), "dt": ("dt", "s"), "chi": ("χ", "deg"),
}
#: The flow's own parameters of a Result, passed back to rpam.solve for the band.
_FLOW_KEYS = ("A", "omega", "gamma_dot", "rate", "angle", "gamma_amplitude", "shape", "flow_file")
_X_AXES = ("t", "theta_D")
LOCK_MAP_VALUES = ("rho", "mean_i", "mean_i_locked", "rho_err", "mean_i_err")
#: Style per backend, applied where that backend is loaded (hv.extension) when an element is
#: made; elsewhere the element has HoloViews' defaults.
_STYLE = {
    "band": {"bokeh": {"color": "#9467bd", "fill_alpha": 0.2, "line_alpha": 0},
             "matplotlib": {"facecolor": "#9467bd", "alpha": 0.2, "linewidth": 0}},
    "path": {"bokeh": {"data_aspect": 1}, "matplotlib": {"aspect": "equal"}},
    "image": {"bokeh": {"cmap": "viridis", "colorbar": True, "tools": ["hover"]},
              "matplotlib": {"cmap": "viridis", "colorbar": True}},
    "boundary": {"bokeh": {"color": "white", "line_width": 2},
                 "matplotlib": {"color": "white", "linewidth": 2}},
}


def _dim(name):
    return hv.Dimension(name, label=_DIMS[name])


def _styled(el, kind):
    loaded = set(hv.Store.loaded_backends())
    for backend, opts in _STYLE[kind].items():
        if backend in loaded:
            el = el.opts(backend=backend, **opts)
    return el


def _values(a):
    """rpam's array as float, masked samples (no real solution) as NaN: gaps in the line."""
    return np.ma.filled(np.ma.asarray(a, dtype=float), np.nan)


def _short(value):
    """The type and the start of the repr of ``value``, on one line."""
    text = " ".join(repr(value).split())
    return f"{type(value).__name__} {text[:57] + '...' if len(text) > 60 else text}"


def _check_result(name, value):
    if not isinstance(value, (rpam.Result, rpam.BatchResult)):
        raise TypeError(f"{name}: expected an rpam.Result or rpam.BatchResult (rpam.solve, "
                        f"rpam.solve_batch), got {_short(value)}")


def _check_lock_map(value):
    if not isinstance(value, rpam.LockMap):
        raise TypeError(f"lock_map: expected an rpam.LockMap (rpam.lock_map), "
                        f"got {_short(value)}")


def _check_choice(name, value, allowed):
    if value not in allowed:
        raise ValueError(f"{name}: {value!r} is not allowed; one of {', '.join(map(repr, allowed))}")


def _title(r):
    return rpam.MODELS[r.model].title


def _vary(batch, vary):
    """The parameter that keys the members of ``batch``: ``vary``, or the one that differs."""
    if vary is None:
        varied = batch.varied()
        if len(varied) > 1:
            raise ValueError(f"vary: more than one parameter differs between the sets "
                             f"({', '.join(varied)}); pass vary= one of them")
        vary = varied[0] if varied else "theta0"
    _check_choice("vary", vary, tuple(_PARAMS))
    return vary


def _key_dim(vary):
    """The key of a batch's NdOverlay: ``vary`` with its unit; legend entries read "φ = 20 deg"."""
    symbol, unit = _PARAMS[vary]
    after = "" if unit == "-" else f" {unit}"
    return hv.Dimension(vary, label=f"{symbol} [{unit}]", value_format=lambda v: f"{symbol} = {v:g}{after}")


# --- the free-rotating band --------------------------------------------------------------------
def _band_of(r, band):
    """The free-rotating Result whose bounds are drawn with ``r``: ``r`` itself when it is the
    band; ``band`` when given; None for ``band=False``; else the band that rpam.solve gives on
    the same flow, duration and samples (None where rpam derives none: a model without phi,
    a Python flow object, a table that changes volume)."""
    if band is False:
        return None
    if band is not None and band is not True:
        if not isinstance(band, rpam.Result) or not band.is_band:
            what = f"model {band.model!r}" if isinstance(band, rpam.Result) else type(band).__name__
            raise TypeError(f"band: expected a free-rotating rpam.Result "
                            f"(rpam.solve('free-rotating', ...)), True, False or None, got {what}")
        return band
    if r.is_band:
        return r
    p = r.params
    if p.get("phi") is None or r.flow.startswith("python:"):
        return None
    kw = {k: p[k] for k in _FLOW_KEYS if p.get(k) is not None}
    try:
        return rpam.solve("free-rotating", phi=p["phi"], t_end=p["t_end"], n_points=p["n_points"],
                          flow=r.flow, **kw)
    except (rpam.ParameterError, OSError):  # no band derived here, or the table's file is gone
        return None


def _theta_band(b, label="free-rotating band"):
    """θ_T_lower ≤ θ_T ≤ θ_T_upper against θ_D, as rpam's band gives them (eq 23)."""
    area = hv.Area((np.asarray(b.theta_D), np.asarray(b.theta_T_lower), np.asarray(b.theta_T_upper)),
                   kdims=[_dim("theta_D")], vdims=[_dim("theta_T_lower"), _dim("theta_T_upper")],
                   label=f"{label}, φ = {b.params['phi']:g} deg")
    return _styled(area, "band")


def _i_band(b, x, label="free-rotating bounds"):
    """The bounds of i, rpam.band_deviation(b), against t or θ_D."""
    lo, hi = rpam.band_deviation(b)
    area = hv.Area((np.asarray(getattr(b, x)), np.asarray(lo), np.asarray(hi)),
                   kdims=[_dim(x)], vdims=[_dim("i_lower"), _dim("i_upper")],
                   label=f"{label}, φ = {b.params['phi']:g} deg")
    return _styled(area, "band")


def _bands(batch, band, vary, draw):
    """The bands drawn with a batch: one per member where phi varies (keyed by ``vary``),
    else the one band of its first member."""
    if band is False:
        return []
    if band is not None and band is not True:
        return [draw(_band_of(batch[0], band))]
    if vary == "phi" or batch[0].is_band:
        found = [(r.params[vary], _band_of(r, None)) for r in batch]
        els = {k: draw(b) for k, b in found if b is not None}
        return [hv.NdOverlay(els, kdims=[_key_dim(vary)])] if els else []
    b = _band_of(batch[0], None)
    return [] if b is None else [draw(b)]


def _over_band(result, band, vary, x, y, draw):
    """The overlay of :func:`theta_T_curve` and :func:`i_curve`: the band(s), drawn by
    ``draw``, under the curve of ``y`` against ``x`` (a batch: an NdOverlay keyed by ``vary``)."""

    def curve(r):
        return hv.Curve((np.asarray(getattr(r, x)), _values(getattr(r, y))), kdims=[_dim(x)],
                        vdims=[_dim(y)], label=_title(r))

    if isinstance(result, rpam.Result):
        b = _band_of(result, band)
        parts = [] if b is None else [draw(b)]
        if not result.is_band:
            parts.append(curve(result))
        return hv.Overlay(parts)
    vary = _vary(result, vary)
    parts = _bands(result, band, vary, draw)
    if not result[0].is_band:
        parts.append(hv.NdOverlay({r.params[vary]: curve(r) for r in result}, kdims=[_key_dim(vary)]))
    return hv.Overlay(parts)


# --- the pictures ------------------------------------------------------------------------------
def theta_T_curve(result, *, band=None, vary=None):
    """θ_T against θ_D, over the free-rotating band.

    Parameters
    ----------
    result : rpam.Result or rpam.BatchResult
        From :func:`rpam.solve` or :func:`rpam.solve_batch`. A free-rotating result is drawn
        as its band only.
    band : None, bool or rpam.Result, optional
        The free-rotating band θ_T_lower ≤ θ_T ≤ θ_T_upper [deg] (eq 23) behind the curve.
        None or True: solved by :func:`rpam.solve` on the result's flow, duration and samples
        (none where rpam derives no band: a model without phi, a Python flow object, a table
        that changes volume); False: no band; a free-rotating Result: that band.
    vary : str, optional
        For a batch: the parameter that keys its curves (default: the one that differs).

    Returns
    -------
    holoviews.Overlay
        The band (``hv.Area``, kdim ``theta_D`` [deg], vdims ``theta_T_lower``,
        ``theta_T_upper`` [deg]) and the curve (``hv.Curve``, kdim ``theta_D``, vdim
        ``theta_T`` [deg]; NaN where the model has no real solution). For a batch, the curves
        are an ``hv.NdOverlay`` keyed by ``vary`` (its unit in the label), and so are the
        bands where phi varies.

    Raises
    ------
    TypeError
        ``result`` is not an rpam.Result or rpam.BatchResult, or ``band`` not a band.
    ValueError
        ``vary`` not given while several parameters differ, or not a parameter.
    """
    _check_result("result", result)
    return _over_band(result, band, vary, "theta_D", "theta_T", _theta_band)


def i_curve(result, *, x="t", band=None, vary=None):
    """The deviation i = θ_D − θ_T against t or θ_D, within the free-rotating bounds.

    Parameters
    ----------
    result : rpam.Result or rpam.BatchResult
        From :func:`rpam.solve` or :func:`rpam.solve_batch` (a free-rotating result: its
        bounds only).
    x : {"t", "theta_D"}
        The horizontal axis: time t [s] or the strain-rate axes θ_D [deg].
    band : None, bool or rpam.Result, optional
        The bounds of i of the free-rotating band, :func:`rpam.band_deviation` [deg]
        (−φ/2 ≤ i ≤ φ/2); as in :func:`theta_T_curve`.
    vary : str, optional
        For a batch: the parameter that keys its curves (default: the one that differs).

    Returns
    -------
    holoviews.Overlay
        The bounds (``hv.Area``, vdims ``i_lower``, ``i_upper`` [deg]) and the curve
        (``hv.Curve``, kdim ``x``, vdim ``i`` [deg]; NaN where the model has no real
        solution); for a batch an ``hv.NdOverlay`` of curves keyed by ``vary``.

    Raises
    ------
    TypeError
        ``result`` is not an rpam.Result or rpam.BatchResult, or ``band`` not a band.
    ValueError
        ``x`` not "t" or "theta_D"; ``vary`` as in :func:`theta_T_curve`.
    """
    _check_result("result", result)
    _check_choice("x", x, _X_AXES)
    return _over_band(result, band, vary, x, "i", lambda b: _i_band(b, x))


def strain_path(result, *, rate=False, vary=None):
    """The strain path the result carries: E_β against E_α (the strain circle of the
    designed field, eq 13), or the strain rate D_β against D_α.

    Parameters
    ----------
    result : rpam.Result or rpam.BatchResult
        From :func:`rpam.solve` or :func:`rpam.solve_batch`.
    rate : bool
        False: the deviatoric strain E_α, E_β [-]; True: the strain rate D_α, D_β [1/s].
    vary : str, optional
        For a batch: the parameter that keys its paths (default: the one that differs).

    Returns
    -------
    holoviews.Curve or holoviews.NdOverlay
        One path in the order of t (kdim ``E_alpha``, vdim ``E_beta``; or ``D_alpha``,
        ``D_beta``); for a batch one per member, keyed by ``vary``.

    Raises
    ------
    TypeError
        ``result`` is not an rpam.Result or rpam.BatchResult.
    """
    _check_result("result", result)
    xn, yn = ("D_alpha", "D_beta") if rate else ("E_alpha", "E_beta")

    def path(r):
        el = hv.Curve((np.asarray(getattr(r, xn)), np.asarray(getattr(r, yn))), kdims=[_dim(xn)],
                      vdims=[_dim(yn)], label="strain rate D" if rate else "strain E")
        return _styled(el, "path")

    if isinstance(result, rpam.Result):
        return path(result)
    vary = _vary(result, vary)
    return hv.NdOverlay({r.params[vary]: path(r) for r in result}, kdims=[_key_dim(vary)])


def lock_map_image(lock_map, *, value="rho"):
    """A lock map as an image over (a, b).

    Parameters
    ----------
    lock_map : rpam.LockMap
        From :func:`rpam.lock_map` or :func:`rpam.default_lock_map`.
    value : {"rho", "mean_i", "mean_i_locked", "rho_err", "mean_i_err"}
        The field shown: the rotation number ρ [-] (0 where locked), the mean deviation i
        [deg] at every cell or at the locked cells only (NaN elsewhere), or their error
        estimates.

    Returns
    -------
    holoviews.Image
        kdims ``a`` [-] (columns, ``lock_map.a``) and ``b`` = A/ω [-] (rows,
        ``lock_map.b``), vdim ``value``; cell ``[j, k]`` is (a[k], b[j]); the bounds are the
        cells' edges (half a step beyond the first and last a and b).

    Raises
    ------
    TypeError
        ``lock_map`` is not an rpam.LockMap.
    ValueError
        ``value`` not one of the fields.
    """
    _check_lock_map(lock_map)
    _check_choice("value", value, LOCK_MAP_VALUES)
    img = hv.Image((np.asarray(lock_map.a), np.asarray(lock_map.b), np.asarray(getattr(lock_map, value))),
                   kdims=[_dim("a"), _dim("b")], vdims=[_dim(value)], label="lock map")
    return _styled(img, "image")


def lock_boundary_curves(lock_map):
    """The lock boundary |a| = a_c(b) of a lock map (``lock_map.a_c``, :func:`rpam.lock_boundary`;
    rho is even in a, so the boundary is at +a_c and at −a_c).

    Parameters
    ----------
    lock_map : rpam.LockMap
        From :func:`rpam.lock_map`.

    Returns
    -------
    holoviews.Overlay
        Two ``hv.Path`` over (``a`` [-], ``b`` [-]): (a_c, b) and (−a_c, b), to overlay on
        :func:`lock_map_image` with ``*``.

    Raises
    ------
    TypeError
        ``lock_map`` is not an rpam.LockMap.
    """
    _check_lock_map(lock_map)
    b, ac = np.asarray(lock_map.b), np.asarray(lock_map.a_c)
    return hv.Overlay([_styled(hv.Path([(a, b)], kdims=[_dim("a"), _dim("b")],
                                       label="lock boundary |a| = a_c(b)"), "boundary")
                       for a in (ac, -ac)])
