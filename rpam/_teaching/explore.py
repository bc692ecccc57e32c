"""What the explorer shows, computed here so that the app holds no formula of the paper.

:func:`explore` solves every model of a view once (a family as one batch per model),
with the strain path, the free-rotating bounds of i and the averaged-i readouts;
:func:`state_at` gives the values at the time cursor; :func:`t_end_for_rotation`
turns a total rotation of theta_D into a duration. Degrees at the boundary.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from .._analysis.measures import window_mean_i
from .._solving.flows import FLOWS, build_flow, dilatant_chi
from .._solving.models import _shearing_coefficient, get_model
from .._solving.solve import DEFAULTS, DILATANT_MODELS, solve_batch
from .._solving.validate import ParameterError, choice, in_range, real_scalar

__all__ = ["explore", "Exploration", "state_at", "t_end_for_rotation", "band_deviation",
           "depends_on", "describe_plots"]

#: The parameters a curve family may vary.
FAMILY_PARAMETERS = ("theta0", "phi", "h")
#: Largest number of curves of one family.
MAX_FAMILY = 12
#: Largest Euler work of one view (steps x curves): about half a second compiled, so
#: that an interactive server never stalls on one session's request.
EXPLORE_MAX_EULER_STEPS = 2.0e7
#: Longest duration of one view [s] (the solver allows more; the explorer stays interactive).
EXPLORE_MAX_T_END = 1000.0
#: Largest adaptive work of one view, summed over its rate models: (rate scale of the field)
#: x (4 max|c| + 1) x t_end [rad], the solver's own measure (its bound is 2e4). An adaptive
#: solve costs about a millisecond per radian of it, so this keeps a view near one second.
EXPLORE_MAX_ADAPTIVE_WORK = 1000.0


def t_end_for_rotation(rotation, omega=None):
    """The duration [s] over which theta_D turns by ``rotation`` [deg] under the RPAM field.

    theta_D = pi/4 - omega t (eq 14), so the rotation ``|theta_D - theta_D^0|`` = ``|omega|`` t.

    Parameters
    ----------
    rotation : float
        Total rotation of the principal strain-rate axes [deg], > 0.
    omega : float, optional
        Angular rate of the field [rad/s], nonzero; default 0.1 pi (section 4).

    Returns
    -------
    float
        t_end [s].

    Examples
    --------
    >>> round(t_end_for_rotation(360.0), 12)
    20.0
    """
    rot = real_scalar("rotation", rotation)
    if not rot > 0:
        raise ParameterError("rotation", rotation, "a total rotation of theta_D > 0 [deg]")
    omega = DEFAULTS["omega"] if omega is None else in_range("omega", omega)
    if omega == 0:
        raise ParameterError("omega", omega, "omega != 0 [rad/s] to set the duration by a rotation")
    return math.radians(rot) / abs(omega)


def depends_on(model, name):
    """Whether the curve of ``model`` depends on parameter ``name`` (theta0, phi or h)."""
    spec = get_model(model)
    if name == "theta0":
        return spec.integrated
    if name == "phi":
        return spec.kind != "coaxial"
    if name == "h":
        return spec.uses_h
    raise ParameterError("family", name, "one of " + ", ".join(FAMILY_PARAMETERS))


def band_deviation(result):
    """The free-rotating bounds of i [deg], (lower, upper) = theta_D - (upper, lower) theta_T.

    For the band of eq (23) they are -phi/2 and +phi/2 at every sample.
    """
    if result.theta_T_lower is None:
        raise ParameterError("model", result.model, "the free-rotating band")
    td = np.asarray(result.theta_D)
    return td - np.asarray(result.theta_T_upper), td - np.asarray(result.theta_T_lower)


def state_at(result, t):
    """The values of ``result`` at the sample nearest to time ``t`` [s] (the time cursor).

    Returns
    -------
    dict
        ``index``, ``t`` [s], ``theta_D``, ``theta_E`` [deg], ``E_alpha``, ``E_beta`` [-],
        ``D_alpha``, ``D_beta`` [1/s], and ``theta_T``, ``i`` [deg] (None where the model
        has no real solution or is the band), ``theta_T_lower``/``theta_T_upper`` for the band.
    """
    tt = np.asarray(result.t)
    tv = real_scalar("t", t)
    k = int(np.clip(np.searchsorted(tt, tv), 0, tt.size - 1))
    if k > 0 and abs(tt[k - 1] - tv) <= abs(tt[k] - tv):
        k -= 1
    out: dict[str, Any] = {"index": k}
    for name in ("t", "theta_D", "theta_E", "E_alpha", "E_beta", "D_alpha", "D_beta"):
        out[name] = float(getattr(result, name)[k])
    for name in ("theta_T", "i"):
        a = getattr(result, name)
        out[name] = None if a is None or np.ma.getmaskarray(a)[k] else float(a[k])
    for name in ("theta_T_lower", "theta_T_upper"):
        a = getattr(result, name)
        out[name] = None if a is None else float(a[k])
    return out


@dataclass(frozen=True, eq=False)
class Exploration:
    """One view of the explorer: every curve it draws, from one call of :func:`explore`.

    Attributes
    ----------
    params : Mapping
        The inputs as solved (t_end [s] resolved from a rotation when given that way).
    models : tuple of str
        The models drawn, in the order asked.
    curves : Mapping of str -> BatchResult
        One batch per model: one curve per family value for models that depend on the
        varied parameter, else one curve.
    family : str or None
        The varied parameter (theta0, phi or h), or None.
    values : tuple of float
        Its values (empty without a family).
    flow : Result
        The strain path (E_alpha, E_beta, D_alpha, D_beta), whatever the models.
    bounds : BatchResult or tuple
        The free-rotating band at each phi drawn, for the +/- phi/2 bounds of i (empty
        under a table that changes volume, where the band is not derived).
    mean_i : Mapping of str -> tuple of (value or None, float or None, str)
        Per model, per curve: the family value, i averaged over ``window`` [deg] and a
        message (``"ok"`` or why there is no average).
    notes : tuple of str
        What a reader must be told about the curves (e.g. where a model has no real solution).
    """

    params: Mapping[str, Any]
    models: tuple
    curves: Mapping[str, Any]
    family: str | None
    values: tuple
    flow: Any
    bounds: Any
    mean_i: Mapping[str, tuple]
    notes: tuple = field(default=())

    def result(self, model, k=0):
        """Curve ``k`` of ``model`` (a :class:`Result`)."""
        return self.curves[model][k]

    def to_csv(self, model):
        """The solver's CSV of what is drawn for ``model``: one curve, or the family in one file
        with a leading column of the varied parameter."""
        batch = self.curves[model]
        if len(batch) == 1:
            return batch[0].to_csv()
        return batch.to_csv(vary=self.family)


def _check_adaptive_work(models, fixed, family, vals, flow, t_end, chi=None):
    """Refuse, before any solve, a view whose adaptive solves would take seconds
    (``flow``: the validated flow object of the view)."""
    rate = [m for m in models if get_model(m).integrated]
    if not rate:
        return
    total = 0.0
    for m in rate:
        spec = get_model(m)
        phis = vals if family == "phi" else (fixed["phi"],)
        hs = (vals if family == "h" else (fixed["h"],)) if spec.uses_h else (None,)
        try:
            phi_r = np.radians([in_range("phi", p) for p in phis])
            h_a = None if hs == (None,) else np.array([float(x) for x in hs])
            chi_r = 0.0 if chi is None else math.radians(in_range("chi", chi))
            if chi is not None and not float(chi) < float(np.degrees(phi_r.min())):
                return  # chi >= phi: the solver names it
            c = np.abs(_shearing_coefficient(phi_r[:, None] if h_a is not None else phi_r,
                                             h_a[None, :] if h_a is not None else None, chi_r))
        except (ParameterError, TypeError, ValueError):
            return  # the solver names the bad input itself
        total += flow.rate_scale() * (4.0 * float(np.max(c)) + 1.0) * t_end
    if total > EXPLORE_MAX_ADAPTIVE_WORK:
        raise ParameterError(
            "t_end", t_end,
            f"rate x duration <= {EXPLORE_MAX_ADAPTIVE_WORK:g} rad for the adaptive solves of one "
            f"view in the explorer (here {total:.3g}): lower t_end, {_RATE_NAMES.get(flow.name, 'the rates')} "
            "or h, raise phi, or use Euler",
        )


#: What sets the rates of each flow, for the message of :func:`_check_adaptive_work`.
_RATE_NAMES = {"rpam": "A", "simple-shear": "gamma_dot", "pure-shear": "rate",
               "cyclic-simple-shear": "gamma_dot", "table": "the table's rates"}


def _values(family, values):
    if family is None:
        return ()
    if family not in FAMILY_PARAMETERS:
        raise ParameterError("family", family, "one of " + ", ".join(FAMILY_PARAMETERS) + ", or none")
    try:
        vals = tuple(values)
    except TypeError:
        raise ParameterError(family, values, "a list of values") from None
    if not 1 <= len(vals) <= MAX_FAMILY:
        raise ParameterError(family, values, f"1 to {MAX_FAMILY} values")
    return tuple(real_scalar(family, v) for v in vals)


def explore(
    models,
    *,
    phi=DEFAULTS["phi"],
    h=DEFAULTS["h"],
    theta0=DEFAULTS["theta0"],
    A=DEFAULTS["A"],
    omega=DEFAULTS["omega"],
    t_end=DEFAULTS["t_end"],
    rotation=None,
    method="adaptive",
    dt=None,
    family=None,
    values=(),
    window=(120.0, 360.0),
    n_points=None,
    chi=None,
    flow="rpam",
    **flow_params,
):
    """Solve every model of one view once, under one flow (the RPAM field by default).

    Parameters
    ----------
    models : sequence of str
        Names of :data:`rpam.MODELS` to draw (may be empty: the strain path only).
    phi : float
        Angle of internal friction [deg].
    h : float
        Parameter of the revised double-shearing model [-] (passed to that model only).
    theta0 : float
        Initial stress axis angle theta_T^0 [deg].
    A : float
        Rate amplitude of the field [1/s].
    omega : float
        Angular rate of the field [rad/s].
    t_end : float
        Duration [s]; ignored when ``rotation`` is given.
    rotation : float, optional
        Total rotation of theta_D [deg] that sets the duration (:func:`t_end_for_rotation`).
    method : {"adaptive", "euler"}
        Integrator of the rate models (the explicit models are always closed form).
    dt : float, optional
        Euler step [s], with ``method="euler"``.
    family : {"theta0", "phi", "h"} or None
        A varied parameter: models that depend on it get one curve per value.
    values : sequence of float
        The family's values (at most 12).
    window : (float, float)
        Rotation [deg] over which i is averaged for the readout (:func:`rpam.window_mean_i`).
    n_points : int, optional
        Samples per curve (solver default when None).
    chi : float, optional
        Angle of dilatancy [deg], 0 <= chi < phi, given to the models with a dilatant form
        (``rpam._solving.solve.DILATANT_MODELS``: their results carry D_v and eps_v); the others are
        drawn incompressible, and a note says so. None: every model incompressible.
    flow : str
        A flow of :data:`rpam.FLOWS` (default ``"rpam"``, eq 8). ``A`` and ``omega`` are
        the RPAM field's; the other flows take their own keywords in ``flow_params``, as
        :func:`rpam.solve` does: ``gamma_dot`` (simple-shear, cyclic-simple-shear),
        ``rate`` [1/s] and ``angle`` [deg] (pure-shear), ``gamma_amplitude`` and ``shape``
        (cyclic-simple-shear), ``flow_file`` (table). A duration by ``rotation`` needs the
        RPAM field (whose axes turn at the steady rate omega).
    **flow_params
        The flow's keywords (see ``flow``).

    Returns
    -------
    Exploration

    Raises
    ------
    ParameterError
        The solver's own error for the first input out of range (its ``name`` is the
        parameter; a family's values are checked under the family's name); or, under
        ``t_end``/``dt``, a view beyond the explorer's interactive bounds
        (:data:`EXPLORE_MAX_T_END`, :data:`EXPLORE_MAX_ADAPTIVE_WORK`,
        :data:`EXPLORE_MAX_EULER_STEPS`), refused before any solve.

    Examples
    --------
    >>> x = explore(["revised-double-shearing", "coaxial"], family="h", values=[1.0, 2.0])
    >>> len(x.curves["revised-double-shearing"]), len(x.curves["coaxial"])
    (2, 1)
    """
    models = tuple(models)
    for m in models:
        get_model(m)
    flow_name = choice("flow", flow, tuple(FLOWS))
    if flow_name == "rpam":
        flow_kw = {"A": A, "omega": omega, **flow_params}
    else:
        flow_kw = dict(flow_params)
        if rotation is not None:
            raise ParameterError("rotation", rotation, "a duration by rotation only with flow='rpam' "
                                 "(the field whose axes turn steadily): give t_end [s]")
    # the flow once, validated as solve validates it (a table is read and checked here)
    fl, _, flow_p = build_flow(flow_name, defaults=DEFAULTS, isochoric=not dilatant_chi(chi), **flow_kw)
    if flow_name == "rpam":
        A, omega = flow_p["A"], flow_p["omega"]
    # a table with a trace is taken by the dilatant models only
    isochoric = flow_name != "table" or fl.isochoric
    if not isochoric:
        kept = tuple(m for m in models if m in DILATANT_MODELS)
        if models and not kept:
            raise ParameterError("models", ", ".join(models), "a model with a dilatant form ("
                                 + ", ".join(DILATANT_MODELS) + ") for a table whose L11 + L22 != 0")
        skipped = [m for m in models if m not in kept]
        models = kept
    if rotation is not None:
        t_end = t_end_for_rotation(rotation, omega)
    t_end = in_range("t_end", t_end)
    if t_end > EXPLORE_MAX_T_END:
        raise ParameterError("t_end", t_end, f"0 < t_end <= {EXPLORE_MAX_T_END:g} [s] in the explorer")
    fl.check_t_end(t_end)
    vals = _values(family, values)
    fixed = {"phi": phi, "h": h, "theta0": theta0}

    if method == "euler" and dt is not None:
        dtv = in_range("dt", dt)
        n_curves = sum(
            (len(vals) if family and depends_on(m, family) else 1)
            for m in models
            if get_model(m).integrated
        )
        steps = t_end / dtv * max(n_curves, 1)
        if n_curves and steps > EXPLORE_MAX_EULER_STEPS:
            raise ParameterError(
                "dt", dt,
                f"(t_end / dt) x curves <= {EXPLORE_MAX_EULER_STEPS:.0e} Euler steps in the explorer "
                f"(here {steps:.3g}): raise dt or shorten t_end",
            )

    if method == "adaptive":
        _check_adaptive_work(models, fixed, family, vals, fl, t_end, chi)

    # every solve of the view gets the flow built above (a table is not read again)
    common = {"flow": fl, "t_end": t_end, "n_points": n_points}
    curves = {}
    notes = [] if isochoric else [f"{get_model(m).title}: not drawn: the table changes volume "
                                  "(L11 + L22 != 0) and this model is incompressible" for m in skipped]
    for m in models:
        spec = get_model(m)
        kw = dict(common)
        for name in ("phi", "h", "theta0"):
            if name == "h" and not spec.uses_h:
                continue
            if name == "phi" and spec.kind == "coaxial":
                continue
            use_family = family == name and depends_on(m, name)
            kw[name] = list(vals) if use_family else fixed[name]
        if spec.integrated:
            kw["method"] = method
            kw["dt"] = dt if method == "euler" else None
        if chi is not None:
            if m in DILATANT_MODELS:
                kw["chi"] = chi
            elif spec.kind != "coaxial":
                notes.append(f"{spec.title}: drawn incompressible (its dilatant form is not derived)")
        batch = solve_batch(m, **kw)
        curves[m] = batch
        for r in batch:
            if not r.success:
                label = spec.title
                if family and depends_on(m, family):
                    label += f" ({family} = {r.params[family]:g})"
                notes.append(f"{label}: {r.message}")

    # The strain path and the +/- phi/2 bounds of i, drawn whatever the models.
    if models:
        flow = curves[models[0]][0]
    else:
        flow = solve_batch("coaxial", **common)[0]
    bphi = list(vals) if family == "phi" else fixed["phi"]
    bounds = curves.get("free-rotating")
    if bounds is None and isochoric:
        bounds = solve_batch("free-rotating", phi=bphi, **common)
    elif bounds is None:  # the band is not derived for a material that changes volume
        bounds = ()

    mean_i = {}
    for m, batch in curves.items():
        rows = []
        for r in batch:
            v = r.params[family] if family and depends_on(m, family) else None
            if r.is_band:
                rows.append((v, None, "the band has no single i"))
                continue
            try:
                rows.append((v, window_mean_i(r, window), "ok"))
            except ParameterError as exc:
                rows.append((v, None, str(exc)))
        mean_i[m] = tuple(rows)

    params = {
        "models": models, "phi": phi, "h": h, "theta0": theta0, "A": A, "omega": omega,
        "t_end": t_end, "rotation": rotation, "method": method, "dt": dt, "family": family,
        "values": vals, "window": tuple(window), "chi": chi, "flow": flow_name,
        **{k: v for k, v in flow_p.items() if v is not None and k not in ("A", "omega")},
    }
    return Exploration(
        params=MappingProxyType(params), models=models, curves=MappingProxyType(curves),
        family=family, values=vals, flow=flow, bounds=bounds,
        mean_i=MappingProxyType(mean_i), notes=tuple(notes),
    )


def _curve_name(view, model, k):
    """'revised double-shearing (h = 2)', 'double-shearing (θ_T⁰ = 22.5°)': the model's title
    and the parameters of its curve ``k`` that the reader needs to tell it apart."""
    r = view.curves[model][k]
    parts = []
    if view.family and depends_on(model, view.family) and len(view.curves[model]) > 1:
        sym, unit = {"theta0": ("θ_T⁰", "°"), "phi": ("φ", "°"), "h": ("h", "")}[view.family]
        parts.append(f"{sym} = {r.params[view.family]:g}{unit}")
    if depends_on(model, "h") and view.family != "h":
        parts.append(f"h = {r.params['h']:g}")
    title = get_model(model).title
    return f"{title} ({', '.join(parts)})" if parts else title


def _curve_sentence(view, model, k):
    """One sentence on curve ``k`` of ``model``: locked or slipping (:func:`rpam.classify`,
    under the RPAM field), its averaged i (:func:`rpam.window_mean_i`), or why there is none."""
    from .._analysis.measures import classify

    r = view.curves[model][k]
    who = _curve_name(view, model, k)
    if r.is_band:
        phi = float(r.params["phi"])
        return f"{who}: θ_T anywhere in the band θ_D ± φ/2 = θ_D ± {phi / 2:g}° (no single curve)."
    lo, hi = view.params["window"]
    _, mean, msg = view.mean_i[model][k]
    if not r.success:
        return f"{who}: no real solution over part of the run (shaded on the plots)."
    resp = None
    if view.params.get("flow", "rpam") == "rpam":
        try:
            resp = classify(r)
        except ParameterError:  # too short to classify: the averaged i alone
            resp = None
    t_end = float(view.params["t_end"])
    if resp is not None and not resp.locked:
        behind = -float(np.ma.filled(r.i, np.nan)[-1])
        where = "behind" if behind >= 0 else "ahead of"
        return (f"{who} slips: θ_T falls {abs(behind):.0f}° {where} θ_D over {t_end:g} s "
                f"({resp.slips} whole slip{'s' if resp.slips != 1 else ''} of 180° after the transient).")
    avg = (f"with mean deviation {mean:.1f}° (i averaged over {lo:g}°–{hi:g}° of rotation)"
           if mean is not None else f"(no averaged i: {msg})")
    if resp is not None:
        return f"{who}: θ_T locks to θ_D {avg}."
    return f"{who}: θ_T follows θ_D {avg}."


def describe_plots(view, x_axis="t"):
    """Text alternatives of the explorer's three plots of ``view`` (an :class:`Exploration`),
    for readers who cannot see them: what each plot shows, and one sentence per curve saying
    whether θ_T locks to θ_D (and its mean deviation, :func:`rpam.window_mean_i`) or slips
    (:func:`rpam.classify`, under the RPAM field), or why there is no average.

    Parameters
    ----------
    view : Exploration
    x_axis : {"t", "theta_D"}
        What the i plot is drawn against.

    Returns
    -------
    dict
        ``{"strain": str, "theta": str, "i": str}``.

    Examples
    --------
    >>> d = describe_plots(explore(["revised-double-shearing"]))
    >>> d["theta"].split(". ", 1)[1]
    'Revised double-shearing (h = 2): θ_T locks to θ_D with mean deviation -24.0° (i averaged over 120°–360° of rotation).'
    """
    x_axis = choice("x_axis", x_axis, ("t", "theta_D"))
    fl = view.flow
    t_end = float(view.params["t_end"])
    td = np.asarray(fl.theta_D, dtype=float)
    sentences = [_curve_sentence(view, m, k) for m in view.models if m in view.curves
                 for k in range(len(view.curves[m]))]
    n = len(sentences)
    curves = " ".join(sentences) if sentences else "No model is shown."
    def pt(a, b, k):  # a point of the path, 3 digits (rounding noise below 1e-12 as 0)
        x, y = (float(v[k]) if abs(float(v[k])) > 1e-12 else 0.0 for v in (a, b))
        return f"({x:.3g}, {y:.3g})"

    ends = (f"E from {pt(fl.E_alpha, fl.E_beta, 0)} to {pt(fl.E_alpha, fl.E_beta, -1)}, "
            f"D from {pt(fl.D_alpha, fl.D_beta, 0)} to {pt(fl.D_alpha, fl.D_beta, -1)} 1/s")
    strain = (f"Strain path of the {view.params.get('flow', 'rpam')} flow over t = 0–{t_end:g} s: {ends}.")
    theta = (f"θ_T against θ_D, {n} curve{'s' if n != 1 else ''}, θ_D from {td[0]:.0f}° to {td[-1]:.0f}°. "
             f"{curves}")
    against = f"t from 0 to {t_end:g} s" if x_axis == "t" else f"θ_D from {td[0]:.0f}° to {td[-1]:.0f}°"
    bounds = ""
    if len(view.bounds):
        phis = sorted({float(b.params["phi"]) for b in view.bounds})
        bounds = " Dashed: the free-rotating bounds ±φ/2 = " + ", ".join(f"±{p / 2:g}°" for p in phis) + "."
    i = f"Deviation i = θ_D − θ_T against {against}.{bounds} {curves}"
    return {"strain": strain, "theta": theta, "i": i}
