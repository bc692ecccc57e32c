"""The entry points: :func:`solve` (one parameter set) and :func:`solve_batch` (many).

Degrees at this boundary, radians inside.
"""

from __future__ import annotations

import math

import numpy as np

from . import validate as V
from .flows import build_flow, dilatant_chi
from .integrate import METHODS, Stats, integrate
from .kept import Kept
from .models import (COSSERAT_NO_SOLUTION, _cosserat_deviation_rad, _shearing_coefficient,
                      _volumetric_rate_rad, get_model)
from .result import BatchResult, Result

__all__ = ["solve", "solve_batch", "DEFAULTS"]

#: The settings of the paper's section 4.
DEFAULTS = {
    "phi": 35.0,
    "h": 2.0,
    "theta0": 45.0,
    "A": 0.04 * math.pi,
    "omega": 0.1 * math.pi,
    "t_end": 20.0,
    "n_points": 2001,
    "dt": 2.0e-5,
}


def solve(
    model,
    *,
    phi=None,
    h=None,
    theta0=45.0,
    A=None,
    omega=None,
    t_end=20.0,
    n_points=None,
    method="adaptive",
    dt=None,
    flow="rpam",
    gamma_dot=None,
    chi=None,
    rate=None,
    angle=None,
    gamma_amplitude=None,
    shape=None,
    flow_file=None,
):
    """Solve one model under one flow: theta_T(t), theta_D(t), i(t) and the strain path.

    Parameters
    ----------
    model : str
        A name of :data:`rpam.MODELS`: ``coaxial``, ``double-shearing``,
        ``revised-double-shearing``, ``free-rotating``, ``cosserat``.
    phi : float
        Angle of internal friction [deg]: 1e-6 <= phi <= 90 (0 <= phi for the band and
        Cosserat-type models); not used by ``coaxial``.
    h : float, optional
        Parameter of ``revised-double-shearing`` [-], 0 <= h <= 1000, or exactly -1,
        which gives back the double-shearing model (eq 24). Required there, refused elsewhere.
    theta0 : float
        Initial angle of the major principal stress axis theta_T^0 [deg], default 45.
    A : float, optional
        Rate amplitude of the RPAM field [1/s], default 0.04 pi (section 4).
    omega : float, optional
        Angular rate of the RPAM field [rad/s], default 0.1 pi (section 4).
    t_end : float
        Duration [s], default 20 (one full turn of theta_D at the default omega).
    n_points : int, optional
        Number of samples on [0, t_end]. Default 2001; for ``euler`` the samples must
        fall on steps (n_points - 1 divides t_end/dt), and the default is the densest
        such grid of at most 2001 samples.
    method : {"adaptive", "euler"}
        ``adaptive``: compiled Dormand-Prince 5(4), local error below
        1e-12 (1 + ``|theta|``) rad per step, stepping onto every sample.
        ``euler``: the paper's integrator, eq (32), with step ``dt``.
    dt : float, optional
        Euler step [s] (required with ``method="euler"``, the paper uses 2e-5).
    flow : {"rpam", "simple-shear", "pure-shear", "cyclic-simple-shear", "table"} or object
        The homogeneous flow: the designed field (8); simple shear V1 = gamma_dot X2; pure
        shear (``rate``, ``angle``); cyclic simple shear (``gamma_dot``, ``gamma_amplitude``,
        ``shape``); a table of L(t) (``flow_file``); or any object with ``rates(t)``, the
        protocol of :class:`rpam.Flow` (integrated by a non-compiled path).
    gamma_dot : float, optional
        Shear rate of ``simple-shear`` [1/s], -100 <= gamma_dot <= 100, or the peak rate of
        ``cyclic-simple-shear``, 0 < gamma_dot <= 100 (required there).
    chi : float, optional
        Angle of dilatancy [deg], 0 <= chi < phi, for ``double-shearing`` (17),
        ``revised-double-shearing`` (25) and ``cosserat`` (34 with chi): the flow prescribes
        the deviatoric rate and the spin, the model's volumetric equation (17a) gives the
        volumetric rate D_v from theta_T, and its integral eps_v (``Result.D_v``,
        ``Result.eps_v``, extension positive). None (the default) or 0 gives the
        incompressible models bit for bit.
    rate : float, optional
        Principal stretching rate of ``pure-shear`` [1/s], 0 < rate <= 100 (required there).
    angle : float, optional
        Angle of the major stretching axis of ``pure-shear`` to X [deg], ``|angle|`` <= 360,
        default 0.
    gamma_amplitude : float, optional
        Strain amplitude of ``cyclic-simple-shear`` [-], 1e-6 <= gamma_amplitude <= 100
        (required there).
    shape : {"triangle", "sine"}, optional
        Wave form of ``cyclic-simple-shear`` (default ``triangle``).
    flow_file : str or path, optional
        The CSV table of ``table`` (required there): header
        ``t_s,L11_per_s,L12_per_s,L21_per_s,L22_per_s``, '#' comment lines, t from 0
        strictly increasing, 2 to 10**6 rows, at most 50 MB, ``|L_ij|`` <= 100, isochoric
        (``|L11 + L22|`` <= 1e-9 max|L|) unless chi > 0; t_end at most its last time.

    Returns
    -------
    Result
        Immutable; named arrays in degrees and seconds, the inputs, and the solver's stats.

    Raises
    ------
    ParameterError
        For any input outside its range; the message names the parameter, the value
        and the allowed range.

    Examples
    --------
    >>> r = solve("double-shearing", phi=35, A=0.02 * math.pi, t_end=3, method="euler", dt=2e-5)
    >>> round(float(r.theta_T[-1]), 6)   # Table 1 prints 52.130523
    52.130525
    """
    return solve_batch(
        model,
        phi=phi,
        h=h,
        theta0=theta0,
        A=A,
        omega=omega,
        t_end=t_end,
        n_points=n_points,
        method=method,
        dt=dt,
        flow=flow,
        gamma_dot=gamma_dot,
        chi=chi,
        rate=rate,
        angle=angle,
        gamma_amplitude=gamma_amplitude,
        shape=shape,
        flow_file=flow_file,
    )[0]


#: Flow samples kept by :func:`_flow_samples` (views with different A, omega or times).
FLOW_SAMPLES_KEPT = 8
#: Longest time grid whose flow samples are kept [points].
FLOW_SAMPLES_MAX_POINTS = 20_001
_samples = Kept(FLOW_SAMPLES_KEPT)


def _flow_samples(fl, t):
    """The flow's part of a Result at times ``t`` (read-only arrays): theta_D and theta_E
    [deg], E_alpha, E_beta, D_alpha, D_beta (eq 6), and the rates D11, D22, D12, W12 [1/s].

    They depend on the flow and the times only, not on the model or its phi, h, theta0, so
    the arrays computed once are shared: by every model of one view, and by the next views
    while only a model parameter changes (the explorer's sliders). The last
    FLOW_SAMPLES_KEPT are kept, keyed by the flow's exact parameters (bytes, so -0.0 is not
    0.0) and the exact times; grids longer than FLOW_SAMPLES_MAX_POINTS are not kept."""
    flow_key = fl.cache_key()  # the parameters' bytes; None: not kept (a Python flow)
    key = (type(fl).__name__, flow_key, t.tobytes())
    keep = flow_key is not None and t.size <= FLOW_SAMPLES_MAX_POINTS
    if keep:
        hit = _samples.get(key)
        if hit is not None:
            return hit
    Ea, Eb, Da, Db = fl.deviators(t)
    out = (np.degrees(fl.theta_D(t)), np.degrees(fl.theta_E(t)), Ea, Eb, Da, Db,
           *(np.array(r, dtype=float) for r in fl.rates(t)))
    for arr in out:
        arr.setflags(write=False)
    out = (*out[:6], out[6:])
    if keep:
        _samples.put(key, out)
    return out


#: The models with a dilatant form, and its equations.
DILATANT_MODELS = {"double-shearing": "(17a, b)", "revised-double-shearing": "(25a, b)",
                   "cosserat": "(17a), (34b)"}


def _volumetric(theta_T, rates, t, phi, chi):
    """D_v [1/s] from eq (17a) at the samples (masked where theta_T is), and eps_v [-], its
    integral from 0, by the cumulative Simpson rule on the samples (the trapezoid rule for
    two samples, or for samples that are not strictly increasing: a t_end so small that
    they round to the same times, as benchmarks/fuzz.py found with t_end = 5e-324). Where theta_T is masked, D_v is masked and eps_v stops there (masked on)."""
    from scipy.integrate import cumulative_simpson, cumulative_trapezoid

    D11, D22, D12, _ = rates
    mask = np.ma.getmaskarray(theta_T)
    Dv = _volumetric_rate_rad(np.radians(theta_T.filled(0.0)), D11, D22, D12, math.radians(phi),
                              math.radians(chi))
    Dv = np.where(mask, 0.0, Dv)
    if t.size >= 3 and np.all(np.diff(t) > 0):
        ev = cumulative_simpson(Dv, x=t, initial=0.0)
    else:
        ev = cumulative_trapezoid(Dv, x=t, initial=0.0)
    ev_mask = np.logical_or.accumulate(mask)
    return np.ma.MaskedArray(Dv, mask=mask), np.ma.MaskedArray(ev, mask=ev_mask)


def euler_unstable_message(ratio, dt):
    """The one-line message of an Euler run beyond Euler's stability limit."""
    lim = V.EULER_STABILITY_LIMIT
    return (
        f"Euler beyond its stability limit: dt x max|df/dtheta_T| = {ratio:.3g} >= {lim:g} "
        f"(f = dtheta_T/dt), so the samples do not approximate the solution: use "
        f"dt < {dt * lim / ratio:.3g} s or method='adaptive'"
    )


def solve_batch(
    model,
    *,
    phi=None,
    h=None,
    theta0=45.0,
    A=None,
    omega=None,
    t_end=20.0,
    n_points=None,
    method="adaptive",
    dt=None,
    flow="rpam",
    gamma_dot=None,
    chi=None,
    rate=None,
    angle=None,
    gamma_amplitude=None,
    shape=None,
    flow_file=None,
):
    """Solve one model for many parameter sets at once (vectorised over phi, h, theta0).

    ``phi``, ``h`` and ``theta0`` may be scalars or arrays; they are broadcast together
    and each combination is one parameter set. Every other argument is as in :func:`solve`
    (angles in degrees; ``chi`` is one value for all sets, below every set's phi). Integrated models advance every set in one vector integration.

    Returns
    -------
    BatchResult
        ``batch[k]`` is the :class:`Result` of set k; ``batch.theta_T`` etc. are stacked
        arrays of shape (n_sets, n_points).

    Examples
    --------
    >>> b = solve_batch("revised-double-shearing", phi=35, h=[1.0, 2.0, 4.0])
    >>> b.theta_T.shape
    (3, 2001)
    """
    spec = get_model(model)
    method = V.choice("method", method, METHODS)

    # --- the flow (rpam._solving.flows.build_flow: each flow's parameters, refused elsewhere) ----
    # a table or a Python flow must be isochoric for the incompressible models (no chi > 0)
    fl, flow, flow_p = build_flow(
        flow, defaults=DEFAULTS, isochoric=not dilatant_chi(chi), A=A, omega=omega,
        gamma_dot=gamma_dot, rate=rate, angle=angle, gamma_amplitude=gamma_amplitude,
        shape=shape, flow_file=flow_file,
    )

    t_end = V.in_range("t_end", t_end)
    fl.check_t_end(t_end)  # a table's span; a Python flow's rates sampled over the run
    if n_points is not None:
        n_points = V.n_points_value(n_points)
    if method == "euler":
        if dt is None:
            raise V.ParameterError("dt", None, "required with method='euler': " + V.describe("dt"))
        dt = V.in_range("dt", dt)
        if not spec.integrated:
            raise V.ParameterError(
                "method", method, f"'adaptive' for model {model!r}, which is not integrated"
            )
    elif dt is not None:
        raise V.ParameterError("dt", dt, "only with method='euler'")

    # --- the model's parameters, broadcast ----------------------------------------------
    if spec.kind == "coaxial":
        if phi is not None:
            V.array_in_range("phi", phi, "phi_band")
    elif phi is None:
        raise V.ParameterError("phi", None, f"required for model {model!r}: " + V.describe("phi"))
    key = "phi" if spec.kind == "rate" else "phi_band"
    phi_a = None if phi is None else V.array_in_range("phi", phi, key)
    if spec.uses_h:
        if h is None:
            raise V.ParameterError("h", None, f"required for model {model!r}: " + V.describe("h"))
        h_a = np.vectorize(V.h_value, otypes=[float])(np.asarray(h, dtype=object))
    elif h is not None:
        raise V.ParameterError("h", h, "only with model 'revised-double-shearing'")
    else:
        h_a = None
    theta0_a = V.array_in_range("theta0", theta0)
    chi_rad = 0.0
    if chi is not None:
        if spec.name not in DILATANT_MODELS:
            raise V.ParameterError("chi", chi, "only with models " + ", ".join(repr(m) for m in DILATANT_MODELS)
                                   + " (the free-rotating band of a dilatant material is not derived)")
        chi = V.chi_value(chi, float(np.min(phi_a)))
        chi_rad = math.radians(chi)
    shape = np.broadcast_shapes(
        *(np.shape(a) for a in (phi_a, h_a, theta0_a) if a is not None)
    )
    n_sets = int(np.prod(shape)) if shape else 1
    if n_sets > V.MAX_BATCH:
        raise V.ParameterError("phi, h, theta0", f"<{n_sets} sets>", f"at most {V.MAX_BATCH} sets")

    def flat(a):
        return None if a is None else np.broadcast_to(a, shape).ravel().astype(float)

    phi_f, h_f, th0_f = flat(phi_a), flat(h_a), flat(theta0_a)

    # --- work bounds: every call finishes in seconds ------------------------------------
    npts_req = n_points or 2001
    if n_sets * npts_req > V.MAX_SAMPLES:
        raise V.ParameterError(
            "n_points", n_points, f"n_points x number of sets <= {V.MAX_SAMPLES:.0e} "
            f"(here {n_sets} sets x {npts_req})"
        )
    if spec.integrated and method == "euler":
        n_steps = t_end / dt  # a float: may be huge
        if not n_steps * n_sets <= V.MAX_EULER_STEPS:
            raise V.ParameterError(
                "dt", dt, f"t_end / dt x number of sets <= {V.MAX_EULER_STEPS:.0e} Euler steps "
                f"(here {n_steps:.3g} x {n_sets})"
            )
    if spec.integrated and method == "adaptive":
        c = np.abs(_shearing_coefficient(np.radians(phi_f), h_f, chi_rad))
        # finite for every accepted input (phi >= PHI_MIN keeps c finite); `not <=` refuses
        # a NaN all the same, should a future input make one
        work = (fl.rate_scale() * (4.0 * c.max() + 1.0) + fl.forcing_rate()) * t_end
        if not work <= V.MAX_ADAPTIVE_WORK:
            raise V.ParameterError(
                "t_end",
                t_end,
                f"(rate + forcing rate) x duration <= {V.MAX_ADAPTIVE_WORK:g} rad for an adaptive "
                f"solve (here {work:.3g}: lower t_end, the flow's rates (A, omega, gamma_dot, rate) "
                f"or h, or raise phi)",
            )

    # --- solve --------------------------------------------------------------------------
    if spec.integrated:
        coef = _shearing_coefficient(np.radians(phi_f), h_f, chi_rad)
        stability = None
        if method == "euler":
            # df/dtheta_T = 2 c (D_alpha cos 2 theta_T + D_beta sin 2 theta_T): at most
            # 2 |c| times the strain-rate circle's radius
            stability = dt * 2.0 * np.abs(coef) * fl.deviator_radius_max()
        t, theta, stats = integrate(
            fl, coef, np.radians(th0_f), t_end=t_end,
            n_points=n_points if (n_points or method == "euler") else 2001, method=method, dt=dt,
        )
    else:
        npts = n_points or 2001
        t = np.linspace(0.0, t_end, npts)
        theta = None
        stats = Stats("explicit", None, None, None, None, 0, 0, "closed form, no integration")
        method = "explicit"

    t.setflags(write=False)  # shared, read-only, by every set (as are the flow's samples)
    theta_D, theta_E, Ea, Eb, Da, Db, rates = _flow_samples(fl, t)

    from .. import __version__

    results = []
    for k in range(n_sets):
        p = {
            "phi": None if phi_f is None else float(phi_f[k]),
            "h": None if h_f is None else float(h_f[k]),
            "theta0": float(th0_f[k]),
            **flow_p,  # A, omega, gamma_dot, rate, angle, ... (None where the flow has none)
            "t_end": t_end,
            "n_points": int(t.size),
            "dt": dt,
            "chi": chi,
        }
        lower = upper = None
        message = "ok"
        ratio = None
        if spec.kind == "rate":
            theta_T = np.ma.MaskedArray(np.degrees(theta[k]), mask=np.zeros(t.size, bool))
            if stability is not None:
                ratio = float(stability[k])
                if not ratio < V.EULER_STABILITY_LIMIT:
                    message = euler_unstable_message(ratio, dt)
        elif spec.kind == "coaxial":
            theta_T = np.ma.MaskedArray(theta_D.copy(), mask=np.zeros(t.size, bool))
        elif spec.kind == "band":
            lower, upper = spec.function(theta_D, p["phi"])
            theta_T = None
        else:  # explicit Cosserat-type
            i_rad, real, _ = _cosserat_deviation_rad(*rates, math.radians(p["phi"]), chi_rad)
            theta_T = np.ma.MaskedArray(theta_D - np.degrees(np.where(real, i_rad, 0.0)), mask=~real)
            n_bad = int((~real).sum())
            if n_bad:
                message = f"{n_bad} of {t.size} samples masked: {COSSERAT_NO_SOLUTION}"
                if chi_rad:
                    message += "; with chi, sin(phi) reads sin(phi - chi) / cos(chi) (34b with chi)"
        i = None if theta_T is None else np.ma.MaskedArray(theta_D - theta_T.data, mask=theta_T.mask)
        D_v = eps_v = None
        if chi is not None:
            D_v, eps_v = _volumetric(theta_T, rates, t, p["phi"], chi)
        eqs = f"{spec.equations} -> {spec.rpam_equations}" if flow == "rpam" else spec.equations
        if chi is not None:
            eqs = DILATANT_MODELS[spec.name] + " with chi; " + eqs
        if spec.integrated and fl.compiled:
            eqs += "; integrator: " + ("Euler (32)" if method == "euler" else "Dormand-Prince 5(4)")
        elif spec.integrated:  # a Python flow: not compiled
            eqs += "; integrator: " + ("Euler (32) in Python" if method == "euler" else "scipy DOP853")
        results.append(
            Result(
                model=spec.name, flow=flow, method=method, params=p, t=t, theta_D=theta_D,
                theta_E=theta_E, E_alpha=Ea, E_beta=Eb, D_alpha=Da, D_beta=Db, theta_T=theta_T,
                i=i, theta_T_lower=lower, theta_T_upper=upper, message=message, stats=stats,
                equations=eqs, version=__version__, euler_stability=ratio, D_v=D_v, eps_v=eps_v,
            )
        )
    return BatchResult(tuple(results))
