"""Fitting a model to a measured series, with profile-likelihood intervals, and ranking models.

:func:`fit` estimates the free parameters of one model (h, phi, theta_T^0, chi where the
model has them) by weighted least squares on the angle residuals taken modulo 180 deg;
:func:`compare` fits several models and ranks them by AIC with Akaike weights against the
coaxial baseline. Degrees at this boundary (phi, theta0, chi, every angle and residual);
the optimiser works in radians inside.

How it is fast enough for an interactive view: the models are integrated by the compiled
Dormand-Prince kernel (``rpam._solving.kernels``) straight onto the data's times, many parameter
sets per call (a robust start on a grid, the Jacobian by central differences); intervals
come from a bracketing root search on the profile, not a scan.
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from .._solving import validate as V
from .._solving.flows import FLOW_PARAMETERS, build_flow
from .measured import LOADING_KEYWORDS, Measured, read_measured
from .._solving.models import _cosserat_deviation_rad, _shearing_coefficient, get_model
from .._solving.result import PARAM_COLUMNS, Result, _r, csv_text, read_only, write_text_atomic
from .._solving.validate import ParameterError

__all__ = ["fit", "compare", "FIT_PARAMETERS", "FIT_DEFAULT_FREE", "COMPARE_MODELS",
           "COMPARE_BASELINE", "FitResult", "Comparison", "Interval"]

#: The parameters each model can fit (the free-rotating model predicts a band, not a curve).
FIT_PARAMETERS = {
    "coaxial": (),
    "double-shearing": ("phi", "theta0", "chi"),
    "revised-double-shearing": ("h", "phi", "theta0", "chi"),
    "cosserat": ("phi", "chi"),
}
#: What :func:`compare` fits of each model unless told otherwise.
FIT_DEFAULT_FREE = {
    "coaxial": (),
    "double-shearing": ("phi",),
    "revised-double-shearing": ("h",),
    "cosserat": ("phi",),
}
#: The models :func:`compare` fits by default, and the baseline every other must beat.
COMPARE_MODELS = ("coaxial", "double-shearing", "revised-double-shearing", "cosserat")
COMPARE_BASELINE = "coaxial"

#: Units at the public boundary.
UNITS = {"h": "", "phi": "deg", "theta0": "deg", "chi": "deg"}
_ANGLES = ("phi", "theta0", "chi")
#: The search range of h [-] (its allowed range); beyond 1000 nothing changes that data
#: could show, so an interval reaching it is reported open (to infinity).
H_MAX = V.LIMITS["h"][1]
#: Relative step of the central differences of the Jacobian.
JAC_STEP = 1e-5
#: Profile statistic below -PROFILE_BETTER: the profile found a better fit (the fit restarts there).
PROFILE_BETTER = 1e-3
#: Restarts of the fit from a better point found while profiling.
MAX_RESTARTS = 3
#: Grid points per free parameter of the robust start (fewer per parameter when several).
GRID_1D = 40
GRID_MAX = 600
#: Grid points of the nuisance parameters at each point of a profile (several free parameters).
PROFILE_GRID_MAX = 200
#: Tolerance of the integrations of a grid (only to choose starts; every fit is at 1e-12).
GRID_TOL = 1e-8
#: Local fits started from the best grid points.
N_STARTS = 3
#: Smallest residual variance [deg^2] (a noise-free fit with unknown sigma: the solver's precision).
VAR_FLOOR = 1e-20
#: The error models of :func:`fit` and :func:`compare`: ``auto`` (AR(1) when the residuals of
#: the white-noise fit have a significant lag-1 autocorrelation, else white), ``white``, ``ar1``.
ERRORS = ("auto", "white", "ar1")
#: Largest |rho| of the AR(1) error model (rho -> 1 is a random walk, not a stationary noise).
RHO_MAX = 0.999
#: Grid of rho before the golden-section search of its maximum likelihood.
RHO_GRID = 41
#: One-sided level of the test of a positive lag-1 autocorrelation that ``errors="auto"`` makes.
AUTO_ALPHA = 0.05
#: Residuals with an RMS at or below this [deg] are the integrator's round-off (tolerance 1e-12
#: relative in radians), not noise: ``errors="auto"`` keeps white noise for them.
NOISE_FLOOR_DEG = 1e-9
#: An effective sample size below this: even the AR(1) interval is approximate (said in the warning).
N_EFF_FEW = 10


# --- results ----------------------------------------------------------------------------
@dataclass(frozen=True)
class Interval:
    """A profile-likelihood interval of one parameter, with how each end was found.

    Attributes
    ----------
    low, high : float
        The ends, in the parameter's public unit ([-] for h, [deg] for the angles);
        -inf or inf where ``low_label`` or ``high_label`` is ``"open"``; nan where
        ``"not computed"``.
    low_label, high_label : str
        ``"closed"``: the profile crosses the threshold there (a limit the data set);
        ``"clipped"``: the profile stays below the threshold up to the parameter's bound
        (h = 0, phi = 90 deg, ...), which is then the end; ``"open"``: it stays below up to
        the end of the search (h = 1000, or theta0 +/- 90 deg: an axis), so the data do not
        bound the parameter on that side; ``"not computed"``.
    level : float
        Confidence level (0.95).
    bound_low, bound_high : float
        The parameter's bounds (the search range) in its public unit.
    """

    low: float
    high: float
    low_label: str
    high_label: str
    level: float
    bound_low: float = -math.inf
    bound_high: float = math.inf

    @property
    def closed(self) -> bool:
        """True when both ends are set by the data (``"closed"``)."""
        return self.low_label == "closed" and self.high_label == "closed"

    @property
    def width(self) -> float:
        """high - low (inf for an open interval)."""
        return float(self.high - self.low)

    @property
    def label(self) -> str:
        """One word or phrase for a UI: ``closed``, ``not computed``, or the open and
        clipped sides (``upper open``, ``lower clipped at 0``, ...)."""
        if self.closed:
            return "closed"
        if "not computed" in (self.low_label, self.high_label):
            return "not computed"
        parts = []
        for side, lab, b in (("lower", self.low_label, self.bound_low), ("upper", self.high_label, self.bound_high)):
            if lab == "clipped":
                parts.append(f"{side} clipped at {b:g}")
            elif lab == "open":
                parts.append(f"{side} open")
        return ", ".join(parts)

    def text(self, digits=None) -> str:
        """``[1.88, 1.98]``; ``[1.2, inf)`` where open; ``[0, 3.1]`` where clipped (see
        :attr:`label`); ``not computed``. ``digits``: decimals (default: 2 significant
        digits of the half width)."""
        if "not computed" in (self.low_label, self.high_label):
            return "not computed"
        if digits is None:
            digits = _decimals(self.width / 2 if math.isfinite(self.width) else math.nan)

        def end(x, lab):
            if lab == "open":
                return "-inf" if x < 0 else "inf"
            return _num(x, digits)

        left = "(" if self.low_label == "open" else "["
        right = ")" if self.high_label == "open" else "]"
        return f"{left}{end(self.low, self.low_label)}, {end(self.high, self.high_label)}{right}"

    def __str__(self):
        t = self.text()
        return t if self.closed or t == "not computed" else f"{t} ({self.label})"

    def as_dict(self) -> dict:
        """Plain numbers (inf as "inf"), for JSON."""
        return {"low": _json_num(self.low), "high": _json_num(self.high), "low_label": self.low_label,
                "high_label": self.high_label, "level": self.level, "label": self.label,
                "bounds": [_json_num(self.bound_low), _json_num(self.bound_high)]}


def _decimals(half_width):
    """Decimals that show about two significant digits of ``half_width``."""
    if not (math.isfinite(half_width) and half_width > 0):
        return None
    return int(min(8, max(0, 1 - math.floor(math.log10(half_width)))))


def _num(x, digits=None):
    x = float(x)
    if not math.isfinite(x):
        return str(x)
    if digits is None:
        return f"{x:.6g}"
    return f"{x:.{digits}f}"


def _json_num(x):
    if x is None:
        return None
    x = float(x)
    if math.isnan(x):
        return None
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x


@dataclass(frozen=True, eq=False)
class FitResult:
    """One model fitted to a measured series.

    Attributes
    ----------
    model : str
        The model's registry name.
    free : tuple of str
        The fitted parameters (``h``, ``phi``, ``theta0``, ``chi``).
    estimates : Mapping
        Best-fit value of each free parameter: h [-], phi, theta0, chi [deg].
    stderr : Mapping
        Standard error of each from the Jacobian, sqrt(diag(s^2 (J^T J)^-1)), in the same
        units; inf where the parameters are not separately identifiable.
    intervals : Mapping of str -> Interval
        The profile-likelihood interval of each free parameter at ``level``.
    parameters : Mapping
        Every model parameter of the best fit (fixed and fitted): the keyword arguments of
        :func:`rpam.solve` for the model (None where not used).
    fixed : Mapping
        The parameters held fixed and their values.
    loading : Mapping
        The flow and its parameters (as in :class:`rpam.Measured`).
    data : Measured
        The series fitted.
    fitted : ndarray
        The model at the data's times [deg], the same quantity as the data (theta_T or i).
    residuals : ndarray
        data - fitted [deg], wrapped to (-90, 90] (an axis is a direction: angles 180 deg
        apart are the same axis); 90 where the model has no real solution.
    valid : ndarray of bool
        False where the model has no real solution (the Cosserat-type model, eq 36).
    n : int
        Number of points.
    k : int
        Number of estimated parameters in AIC and BIC: the free parameters, plus one
        when sigma is estimated.
    sigma_known : bool
        True when the data give each point's sigma (the likelihood uses it); False when
        one common sigma is estimated.
    sigma : float
        With sigma known: sqrt(chi2 / (n - len(free))), the square root of the reduced
        chi-square (about 1 when model and sigmas fit the data); with sigma estimated:
        the estimate sqrt(sum r^2 / (n - len(free))) [deg].
    chi2 : float or None
        sum (r / sigma)^2 with sigma known; None otherwise.
    sse : float
        sum r^2 [deg^2].
    rms : float
        sqrt(mean r^2) [deg].
    log_likelihood : float
        The maximised Gaussian log-likelihood (sigma known, or maximised over it).
    aic, bic : float
        -2 log L + 2 k and -2 log L + k ln n.
    level : float
        Confidence level of the intervals.
    statistic : str
        The rule of the intervals: ``delta chi2 <= 3.84`` (sigma known) or
        ``n ln(S/S_min) <= 3.84`` (sigma estimated), with the level's quantile.
    converged : bool
        True when the optimiser reported convergence and no better fit turned up while
        profiling.
    message : str
        What happened: the optimiser's message and every note (a parameter at a bound,
        parameters that are not separately identifiable, unreal samples).
    result : Result or None
        The best-fit solution from :func:`rpam.solve` over [0, last time] (at the data's
        times when they are the uniform grid of a solve), for plotting next to the data.
    nfev : int
        Model evaluations (trajectories integrated).
    profiles : Mapping of str -> tuple of ndarray
        For each free parameter, the points (values, statistic) where its profile was
        evaluated (sorted by value), for a plot of the profile.
    errors : str
        The error model of the likelihood: ``"white"`` (independent errors) or ``"ar1"``
        (consecutive residuals correlated by ``rho``, estimated jointly; k counts it).
    rho : float
        The AR(1) coefficient (maximum likelihood, with the parameters); nan with white noise.
    autocorrelation : float
        The lag-1 autocorrelation of the residuals (divided by sigma when given),
        sum r_k r_(k-1) / sum r_k^2.
    n_effective : float
        The effective sample size n (1 - rho) / (1 + rho), with ``rho`` (AR(1)) or the
        lag-1 autocorrelation (white); n where that is <= 0.
    warning : str
        One line when the residuals' autocorrelation is significant (the white-noise
        interval is then unreliable: too narrow for a positive one), saying what was done;
        "" otherwise.
    """

    model: str
    free: tuple
    estimates: Mapping[str, float]
    stderr: Mapping[str, float]
    intervals: Mapping[str, Interval]
    parameters: Mapping[str, Any]
    fixed: Mapping[str, Any]
    loading: Mapping[str, Any]
    data: Measured
    fitted: np.ndarray
    residuals: np.ndarray
    valid: np.ndarray
    n: int
    k: int
    sigma_known: bool
    sigma: float
    chi2: float | None
    sse: float
    rms: float
    log_likelihood: float
    aic: float
    bic: float
    level: float
    statistic: str
    converged: bool
    message: str
    result: Result | None = None
    nfev: int = 0
    profiles: Mapping[str, tuple] = field(default_factory=dict)
    errors: str = "white"
    rho: float = math.nan
    autocorrelation: float = math.nan
    n_effective: float = math.nan
    warning: str = ""

    def __post_init__(self):
        for name in ("fitted", "residuals", "valid"):
            object.__setattr__(self, name, read_only(getattr(self, name)))
        for name in ("estimates", "stderr", "intervals", "parameters", "fixed", "loading"):
            object.__setattr__(self, name, MappingProxyType(dict(getattr(self, name))))
        prof = {k: (read_only(x), read_only(s)) for k, (x, s) in dict(self.profiles).items()}
        object.__setattr__(self, "profiles", MappingProxyType(prof))

    # --- conveniences -------------------------------------------------------------------
    def solve_kwargs(self) -> dict:
        """The keyword arguments of :func:`rpam.solve` that give the best fit (model
        parameters in degrees, and the loading); the model is ``self.model``."""
        kw = {k: v for k, v in self.parameters.items() if v is not None}
        kw.update(_solve_loading(self.loading))
        return kw

    def estimate_text(self, name) -> str:
        """``h = 1.93`` (angles with ``deg``), with the decimals the interval supports."""
        iv = self.intervals[name]
        hw = iv.width / 2 if iv.closed else self.stderr.get(name, math.nan)
        d = _decimals(hw)
        unit = " deg" if UNITS[name] == "deg" else ""
        return f"{name} = {_num(self.estimates[name], d)}{unit}"

    def interval_text(self, name) -> str:
        """``interval = [1.88, 1.98]`` (with the label where not closed)."""
        iv = self.intervals[name]
        unit = " deg" if UNITS[name] == "deg" and iv.text() != "not computed" else ""
        lab = "" if iv.closed or iv.text() == "not computed" else f" ({iv.label})"
        return f"interval = {iv.text()}{unit}{lab}"

    def residuals_text(self) -> str:
        """``residuals = lag-1 autocorrelation 0.88, effective sample size 13 of 201; errors =
        AR(1), rho = 0.87``: the correlation of the residuals and the error model used."""
        err = "white noise" if self.errors == "white" else f"AR(1), rho = {self.rho:.3f}"
        return (f"residuals = lag-1 autocorrelation {_num(self.autocorrelation, 3)}, effective sample size "
                f"{self.n_effective:.0f} of {self.n}; errors = {err}")

    def summary(self) -> str:
        """The text the CLI prints: each estimate and its interval first, then the rest."""
        lines = []
        for name in self.free:
            lines += [self.estimate_text(name), self.interval_text(name)]
        pct = f"{100 * self.level:g} %"
        for name in self.free:
            unit = " deg" if UNITS[name] == "deg" else ""
            lines.append(f"standard error of {name} = {_num(self.stderr[name], None)}{unit}")
        fixed = ", ".join(f"{k} = {_num(v)}{' deg' if UNITS.get(k) == 'deg' else ''}"
                          for k, v in self.fixed.items() if v is not None)
        lines.append(f"model = {self.model} (free: {', '.join(self.free) or 'none'}"
                     + (f"; fixed: {fixed}" if fixed else "") + ")")
        lines.append("flow = " + _loading_text(self.loading))
        sig = ("sigma given per point" if self.sigma_known else
               f"sigma estimated = {_num(self.sigma)} deg")
        lines.append(f"data = {self.data.source}: {self.n} points of {self.data.column}, {sig}")
        lines.append(f"rms = {_num(self.rms)} deg")
        lines.append(self.residuals_text())
        if self.warning:
            lines.append(f"warning = {self.warning}")
        if self.chi2 is not None:
            lines.append(f"chi2 = {_num(self.chi2)} (reduced {_num(self.sigma ** 2)})")
        lines.append(f"aic = {_num(self.aic)}, bic = {_num(self.bic)} (log L = {_num(self.log_likelihood)}, k = {self.k})")
        if self.free:
            lines.append(f"intervals = {pct} profile likelihood: {self.statistic}")
        lines.append(f"converged = {'yes' if self.converged else 'no'}: {self.message}")
        return "\n".join(lines)

    def __str__(self):
        return self.summary()

    def as_dict(self) -> dict:
        """Plain numbers and strings (inf as "inf", nan as None), for JSON."""
        return {
            "model": self.model,
            "free": list(self.free),
            "estimates": {k: _json_num(v) for k, v in self.estimates.items()},
            "stderr": {k: _json_num(v) for k, v in self.stderr.items()},
            "intervals": {k: v.as_dict() for k, v in self.intervals.items()},
            "parameters": {k: _json_num(v) for k, v in self.parameters.items()},
            "fixed": {k: _json_num(v) for k, v in self.fixed.items()},
            "loading": {k: (_json_num(v) if isinstance(v, (int, float)) else v) for k, v in self.loading.items()},
            "data": {"source": self.data.source, "column": self.data.column, "n": self.n},
            "n": self.n, "k": self.k, "sigma_known": self.sigma_known, "sigma": _json_num(self.sigma),
            "chi2": _json_num(self.chi2), "sse_deg2": _json_num(self.sse), "rms_deg": _json_num(self.rms),
            "log_likelihood": _json_num(self.log_likelihood), "aic": _json_num(self.aic),
            "bic": _json_num(self.bic), "level": self.level, "statistic": self.statistic,
            "converged": self.converged, "message": self.message, "nfev": self.nfev,
            "errors": self.errors, "rho": _json_num(self.rho), "autocorrelation": _json_num(self.autocorrelation),
            "n_effective": _json_num(self.n_effective), "warning": self.warning,
            "command": None if self.result is None else self.result.command(),
        }

    def to_json(self) -> str:
        """:meth:`as_dict` as JSON text."""
        return json.dumps(self.as_dict(), indent=2)

    def columns(self) -> dict[str, np.ndarray]:
        """The data and the fit as CSV columns: ``t_s``, the measured column, ``sigma_deg``
        (when given), ``theta_D_deg``, the fit (``theta_T_fit_deg`` or ``i_fit_deg``),
        ``residual_deg`` and ``valid`` (1 or 0)."""
        cols = self.data.columns()
        cols[f"{self.data.kind}_fit_deg"] = self.fitted
        cols["residual_deg"] = self.residuals
        cols["valid"] = self.valid.astype(float)
        return cols

    def metadata(self) -> list[tuple[str, str]]:
        """The ``# key: value`` lines of :meth:`to_csv`: the fit, then the loading and the
        best-fit parameters as ``rpam solve`` writes them (so the file reads back with
        :func:`rpam.read_measured` and fits again)."""
        from .. import __version__

        meta = [("rpam", __version__), ("fit", f"{self.model}, free: {', '.join(self.free) or 'none'}")]
        for name in self.free:
            iv = self.intervals[name]
            meta.append((f"estimate_{name}", _r(self.estimates[name])))
            meta.append((f"stderr_{name}", _r(self.stderr[name])))
            meta.append((f"interval_{name}", f"{_r(iv.low)}, {_r(iv.high)} ({iv.low_label}, {iv.high_label})"))
        meta += [("n", str(self.n)), ("k", str(self.k)), ("rms_deg", _r(self.rms)), ("sigma_known", str(self.sigma_known)),
                 ("sigma", _r(self.sigma)), ("aic", _r(self.aic)), ("bic", _r(self.bic)),
                 ("log_likelihood", _r(self.log_likelihood)), ("level", _r(self.level)),
                 ("statistic", self.statistic), ("errors", self.errors), ("rho", _r(self.rho)),
                 ("autocorrelation", _r(self.autocorrelation)), ("n_effective", _r(self.n_effective)),
                 ("warning", self.warning), ("converged", str(self.converged)),
                 ("message", self.message), ("model", self.model), ("flow", self.loading["flow"])]
        for name in FLOW_PARAMETERS[self.loading["flow"]]:
            key = PARAM_COLUMNS[name][0]
            v = self.loading.get(name)
            if v is not None:
                meta.append((key, str(v) if isinstance(v, str) else _r(v)))
        if self.loading.get("flow_file_sha256"):
            meta.append(("flow_file_sha256", self.loading["flow_file_sha256"]))
        for name in ("phi", "h", "theta0", "chi"):
            v = self.parameters.get(name)
            if v is not None:
                meta.append((PARAM_COLUMNS[name][0], _r(v)))
        if self.result is not None:
            meta.append(("command", self.result.command()))
        return meta

    def to_csv(self, path=None) -> str:
        """The CSV of the data and the fit (metadata lines starting with '#', see
        :meth:`metadata`, then :meth:`columns`); with ``path``, also written to that file
        through a temporary name.

        Parameters
        ----------
        path : str or path-like, optional
            Where to write it.

        Returns
        -------
        str
            The CSV text.
        """
        return csv_text(self.metadata(), self.columns(), path)

    def _repr_html_(self):  # pragma: no cover - Jupyter
        import html

        return "<pre>" + html.escape(self.summary()) + "</pre>"


@dataclass(frozen=True, eq=False)
class Comparison:
    """Models fitted to one series, ranked by AIC.

    Attributes
    ----------
    fits : tuple of FitResult
        One per model, best (lowest AIC) first.
    baseline : str
        The model every other must beat (``coaxial``: no parameter, i = 0).
    delta_aic : tuple of float
        AIC - min AIC of each fit, in the order of ``fits``.
    weights : tuple of float
        Akaike weights exp(-delta/2) / sum exp(-delta/2), in the order of ``fits``.
    errors : str
        The error model every fit of the ranking used (``"white"`` or ``"ar1"``): one for
        all, so that the AICs compare.
    warning : str
        One line when the residuals of the best white-noise fit are significantly
        autocorrelated (what was done about it); "" otherwise.
    rho : float
        With AR(1) errors, the one rho every model was fitted with: the maximum-likelihood
        rho of ``rho_model`` (nan with white noise).
    rho_model : str
        The model whose AR(1) fit gave ``rho`` ("" with white noise).
    """

    fits: tuple
    baseline: str
    delta_aic: tuple
    weights: tuple
    errors: str = "white"
    warning: str = ""
    rho: float = math.nan
    rho_model: str = ""

    @property
    def best(self) -> FitResult:
        """The fit with the lowest AIC."""
        return self.fits[0]

    @property
    def models(self) -> tuple:
        """The models, in rank order."""
        return tuple(f.model for f in self.fits)

    def __getitem__(self, model) -> FitResult:
        for f in self.fits:
            if f.model == model:
                return f
        raise KeyError(model)

    def __len__(self):
        return len(self.fits)

    def __iter__(self):
        return iter(self.fits)

    def beats_baseline(self, model) -> bool | None:
        """True when ``model`` has a lower AIC than the baseline; None for the baseline."""
        if model == self.baseline:
            return None
        return bool(self[model].aic < self[self.baseline].aic)

    def rows(self) -> list[dict]:
        """The ranking table, one dict per model in rank order: rank, model, free,
        estimates, k, n, rms_deg, aic, delta_aic, weight, bic, beats_baseline (True,
        False, or None for the baseline itself), converged."""
        out = []
        for r, (f, d, w) in enumerate(zip(self.fits, self.delta_aic, self.weights), 1):
            out.append({
                "rank": r, "model": f.model, "free": list(f.free),
                "estimates": {k: _json_num(v) for k, v in f.estimates.items()}, "k": f.k, "n": f.n,
                "rms_deg": f.rms, "aic": f.aic, "delta_aic": d, "weight": w, "bic": f.bic,
                "beats_baseline": self.beats_baseline(f.model), "converged": f.converged,
                "errors": f.errors, "rho": f.rho, "autocorrelation": f.autocorrelation,
                "n_effective": f.n_effective,
            })
        return out

    def summary(self) -> str:
        """The ranking table as text (what ``rpam fit --compare`` prints)."""
        head = ["rank", "model", "estimates", "k", "rms [deg]", "AIC", "dAIC", "weight", "BIC",
                f"vs {self.baseline}"]
        table = [head]
        for row, f in zip(self.rows(), self.fits):
            est = ", ".join(f.estimate_text(k) for k in f.free) or "-"
            beat = row["beats_baseline"]
            vs = "baseline" if beat is None else ("beats it" if beat else "does not beat it")
            table.append([str(row["rank"]), f.model, est, str(f.k), f"{f.rms:.4g}", f"{f.aic:.2f}",
                          f"{row['delta_aic']:.2f}", f"{row['weight']:.3f}", f"{f.bic:.2f}", vs])
        widths = [max(len(r[j]) for r in table) for j in range(len(head))]
        lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in table]
        d = self.fits[0].data
        sig = "sigma given per point" if self.fits[0].sigma_known else "sigma estimated per model"
        lines.append(f"data = {d.source}: {d.n} points of {d.column}, {sig}; flow = {_loading_text(self.fits[0].loading)}")
        lines.append(f"ranked by AIC = -2 log L + 2 k; weight = exp(-dAIC/2) / sum; every model must beat "
                     f"{self.baseline} (no parameter)")
        b = self.fits[0]
        if self.errors == "ar1":
            lines.append(f"errors = AR(1) with rho = {_num(self.rho, 3)} for every model (the maximum-likelihood "
                         f"rho of {self.rho_model}); effective sample size {b.n_effective:.0f} of {b.n}")
        else:
            lines.append(f"errors = white noise; {b.model}: lag-1 autocorrelation {_num(b.autocorrelation, 3)}, "
                         f"effective sample size {b.n_effective:.0f} of {b.n}")
        if self.warning:
            lines.append(f"warning = {self.warning}")
        notes = [f"{f.model}: {f.message}" for f in self.fits if not f.converged]
        lines += [f"not converged: {n}" for n in notes]
        return "\n".join(lines)

    def __str__(self):
        return self.summary()

    def as_dict(self) -> dict:
        """The table and every fit, for JSON."""
        rows = self.rows()
        for r in rows:
            for key in ("rms_deg", "aic", "delta_aic", "weight", "bic", "rho", "autocorrelation", "n_effective"):
                r[key] = _json_num(r[key])
        return {"baseline": self.baseline, "errors": self.errors, "warning": self.warning,
                "rho": _json_num(self.rho), "rho_model": self.rho_model, "ranking": rows,
                "fits": [f.as_dict() for f in self.fits]}

    def to_json(self) -> str:
        """:meth:`as_dict` as JSON text."""
        return json.dumps(self.as_dict(), indent=2)

    def to_csv(self, path=None) -> str:
        """The ranking table as CSV (one row per model, rank order); with ``path``, also
        written to that file through a temporary name.

        Parameters
        ----------
        path : str or path-like, optional
            Where to write it.

        Returns
        -------
        str
            The CSV text.
        """
        buf = io.StringIO()
        buf.write(f"# baseline: {self.baseline}\n")
        buf.write("rank,model,free,estimates,k,n,rms_deg,aic,delta_aic,weight,bic,beats_baseline,converged,"
                  "errors,rho,autocorrelation,n_effective\n")
        for r in self.rows():
            est = " ".join(f"{k}={_r(v)}" for k, v in r["estimates"].items())
            beat = "" if r["beats_baseline"] is None else str(r["beats_baseline"])
            buf.write(",".join([str(r["rank"]), r["model"], " ".join(r["free"]), est, str(r["k"]), str(r["n"]),
                                _r(r["rms_deg"]), _r(r["aic"]), _r(r["delta_aic"]), _r(r["weight"]),
                                _r(r["bic"]), beat, str(r["converged"]), r["errors"], _r(r["rho"]), _r(r["autocorrelation"]),
                                _r(r["n_effective"])]) + "\n")
        text = buf.getvalue()
        if path is not None:
            write_text_atomic(path, text)
        return text


def _loading_text(loading):
    name = loading["flow"]
    units = {"A": "1/s", "omega": "rad/s", "gamma_dot": "1/s", "rate": "1/s", "angle": "deg",
             "gamma_amplitude": "", "shape": "", "flow_file": ""}
    parts = []
    for k in FLOW_PARAMETERS[name]:
        v = loading.get(k)
        if v is None:
            continue
        parts.append(f"{k} = {v if isinstance(v, str) else _num(v)}{(' ' + units[k]) if units[k] else ''}")
    return f"{name} ({', '.join(parts)})" if parts else name


def _solve_loading(loading):
    name = loading["flow"]
    kw = {"flow": name}
    for k in FLOW_PARAMETERS[name]:
        if loading.get(k) is not None:
            kw[k] = loading[k]
    return kw


# --- the problem: the model at the data's times, residuals, cost ----------------------------
def _wrap(r):
    """Angles [deg] wrapped to (-90, 90]."""
    return 90.0 - np.mod(90.0 - r, 180.0)


class _Problem:
    """One model, one data set, the free parameters (internal units: h, radians)."""

    def __init__(self, data, spec, fl, free, fixed, bounds):
        self.data = data
        self.spec = spec
        self.fl = fl
        self.free = tuple(free)
        self.fixed = fixed  # public units, every model parameter
        self.lo = np.array([b[0] for b in bounds], dtype=float)
        self.hi = np.array([b[1] for b in bounds], dtype=float)
        t = data.t
        self.prepend = t[0] > 0.0
        self.t_out = np.ascontiguousarray(np.concatenate(([0.0], t)) if self.prepend else t)
        self.y = data.values
        self.w = None if data.sigma is None else 1.0 / data.sigma
        self.n = t.size
        self.nfev = 0
        self.theta_D = data.theta_D
        # the AR(1) error model (off: white noise, the least squares of before): consecutive
        # points correlated by rho, by rho ** (dt / median dt) where the spacing is uneven
        self.ar1 = False
        self.rho_fixed = None  # a rho held fixed (compare: the first model's, for every model)
        self._last = None  # (x bytes, rho) of the last fun(x), for jac_w(x)
        dt = np.diff(t)
        ratio = dt / np.median(dt) if dt.size else dt
        self.dt_ratio = None if np.allclose(ratio, 1.0, rtol=1e-6, atol=0.0) else ratio
        self.L_min = float(np.sum(np.log1p(-RHO_MAX ** (2.0 * (np.ones(dt.size) if self.dt_ratio is None
                                                                 else self.dt_ratio)))))
        if spec.kind == "rate":
            self.pieces = fl.pieces(float(t[-1]))
            if self.pieces is not None:
                self.pieces = tuple(np.ascontiguousarray(a, dtype=float) for a in self.pieces)
            # the work bound of an adaptive solve (rpam.solve_batch) as a bound on |coef|
            room = V.MAX_ADAPTIVE_WORK / float(t[-1]) - fl.forcing_rate()
            self.c_max = max(room / max(fl.rate_scale(), 1e-300) - 1.0, 0.0) / 4.0
        if spec.kind == "explicit":
            self.rates = tuple(np.asarray(r, dtype=float) for r in fl.rates(t))

    def values(self, X):
        """Every model parameter (internal units) for the rows of X: dict name -> (m,) array."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        m = X.shape[0]
        out = {}
        for name in ("h", "phi", "theta0", "chi"):
            if name in self.free:
                out[name] = X[:, self.free.index(name)]
            else:
                v = self.fixed.get(name)
                if v is None:
                    out[name] = None
                    continue
                out[name] = np.full(m, float(v) if name == "h" else math.radians(v))
        if out.get("chi") is not None and out.get("phi") is not None:
            # chi < phi (a box bound cannot say it when both are free)
            out["chi"] = np.minimum(out["chi"], out["phi"] * (1.0 - 1e-9))
        return out, m

    def coefficient(self, X):
        """(m,) c of a rate model, d theta_T / dt = c (16b's right side) - W12 (eqs 17b, 25b)."""
        p, _ = self.values(X)
        chi = 0.0 if p["chi"] is None else p["chi"]
        return np.asarray(_shearing_coefficient(p["phi"], p["h"] if self.spec.uses_h else None, chi), dtype=float)

    def predict(self, X, tol=None):
        """(m, n) model values [deg] (theta_T or i, as the data) and (m, n) validity;
        ``tol``: the integrator's rtol = atol (default that of rpam.solve, 1e-12)."""
        p, m = self.values(X)
        self.nfev += m
        kind = self.spec.kind
        valid = np.ones((m, self.n), dtype=bool)
        if kind == "coaxial":
            theta_T = np.broadcast_to(self.theta_D, (m, self.n))
        elif kind == "rate":
            from .._solving.kernels import dopri5_kernel, dopri5_pieces_kernel
            from .._solving.integrate import ADAPTIVE_ATOL, ADAPTIVE_RTOL, MAX_ADAPTIVE_STEPS

            rtol, atol = (ADAPTIVE_RTOL, ADAPTIVE_ATOL) if tol is None else (tol, tol)

            coef = np.ascontiguousarray(np.clip(self.coefficient(X), -self.c_max, self.c_max))
            th0 = np.ascontiguousarray(p["theta0"], dtype=float)
            if self.pieces is None:
                p0, p1 = self.fl.params()
                theta, *_, status = dopri5_kernel(self.fl.code, p0, p1, coef, th0, self.t_out,
                                                  rtol, atol, MAX_ADAPTIVE_STEPS)
            else:
                seg_t, ra, rb = self.pieces
                theta, *_, status = dopri5_pieces_kernel(seg_t, ra, rb, coef, th0, self.t_out,
                                                         rtol, atol, MAX_ADAPTIVE_STEPS)
            if self.prepend:
                theta = theta[:, 1:]
            theta_T = np.degrees(theta)
            valid = np.isfinite(theta_T)
        else:  # explicit Cosserat-type
            chi = np.zeros(m) if p["chi"] is None else p["chi"]
            i_rad, real, _ = _cosserat_deviation_rad(*(r[None, :] for r in self.rates), p["phi"][:, None],
                                                     chi[:, None])
            valid = np.asarray(real)
            theta_T = self.theta_D[None, :] - np.degrees(np.where(valid, i_rad, 0.0))
        pred = theta_T if self.data.kind == "theta_T" else self.theta_D[None, :] - theta_T
        return np.asarray(pred, dtype=float), valid

    def residuals(self, X, tol=None):
        """(m, n) data - model, wrapped to (-90, 90] [deg]; 90 where the model has no value."""
        pred, valid = self.predict(X, tol)
        r = _wrap(self.y[None, :] - pred)
        return np.where(valid, r, 90.0), pred, valid

    def cost(self, X, tol=None):
        """(m,) chi2 (sigma known) or sum r^2 [deg^2] of each row of X (``tol``: as in predict).
        With the AR(1) error model, rho maximised out for each row: sum e^2 + L (sigma known)
        or sum e^2 exp(L / n) (sigma estimated), e the whitened residuals, L = sum ln(1 - rho_k^2),
        so that the profile statistic (:func:`_statistic`) is the likelihood ratio."""
        r, _, valid = self.residuals(X, tol)
        if self.w is not None:
            r = r * self.w
        if self.ar1:
            return self.ar1_cost(r, self.rho_of(r, valid), valid)
        return np.sum(r * r, axis=1)

    def fun(self, x):
        r, _, valid = self.residuals(x[None, :])
        r = r[0]
        z = r * self.w if self.w is not None else r
        if not self.ar1:
            return z
        rho = self.rho_of(z[None, :], valid)
        e = self.whiten(z[None, :], rho, valid)[0]
        _, L = self.ar1_sums(z[None, :], rho, valid)
        self._last = (x.tobytes(), rho, float(L[0]), valid)
        if self.w is not None:  # sum f^2 = sum e^2 + L - L_min: the cost up to a constant
            return np.append(e, math.sqrt(max(float(L[0]) - self.L_min, 0.0)))
        return e * math.exp(float(L[0]) / (2 * self.n))

    # --- the AR(1) error model --------------------------------------------------------------
    def _rho_k(self, rho, valid=None):
        """(m, n-1) the correlation of each point with the one before, for rho (m,); 0 where
        either point has no model value (``valid`` False: its 90 deg residual is a penalty,
        independent of its neighbours, not a noise to predict from them)."""
        rho = np.asarray(rho, dtype=float)[:, None]
        if self.dt_ratio is None:
            rk = np.broadcast_to(rho, (rho.shape[0], self.n - 1))
        else:
            rk = np.sign(rho) * np.abs(rho) ** self.dt_ratio[None, :]
        if valid is not None and not valid.all():
            rk = np.where(valid[:, 1:] & valid[:, :-1], rk, 0.0)
        return rk

    def ar1_sums(self, z, rho, valid=None):
        """(sum e^2, L) of each row of z (m, n) at rho (m,): e the whitened residuals
        (e_1 = z_1, e_k = (z_k - rho_k z_{k-1}) / sqrt(1 - rho_k^2)), L = sum ln(1 - rho_k^2)."""
        rk = self._rho_k(rho, valid)
        d = z[:, 1:] - rk * z[:, :-1]
        q = 1.0 - rk * rk
        return z[:, 0] ** 2 + np.sum(d * d / q, axis=1), np.sum(np.log(q), axis=1)

    def _ar1_objective(self, S, L):
        if self.w is not None:  # -2 log L up to a constant
            return S + L
        return np.log(np.maximum(S, VAR_FLOOR)) + L / self.n  # (-2 log L - const) / n

    def ar1_cost(self, z, rho, valid=None):
        S, L = self.ar1_sums(z, rho, valid)
        if self.w is not None:
            return S + L
        return np.maximum(S, VAR_FLOOR) * np.exp(L / self.n)

    def rho_of(self, z, valid=None):
        """(m,) the maximum-likelihood rho in [-RHO_MAX, RHO_MAX] for each row of z (m, n) (sigma
        given, or maximised out): the best of a grid, then a golden-section search around it;
        ``rho_fixed`` where it is set."""
        m = z.shape[0]
        if self.rho_fixed is not None:
            return np.full(m, self.rho_fixed)
        if valid is not None and valid.all():
            valid = None
        if self.dt_ratio is None and valid is None:  # three sums per row, then every rho costs O(1)
            z0, A = z[:, 0] ** 2, np.sum(z[:, 1:] ** 2, axis=1)
            B, C = np.sum(z[:, 1:] * z[:, :-1], axis=1), np.sum(z[:, :-1] ** 2, axis=1)

            def obj(rho):
                q = 1.0 - rho * rho
                S = z0 + np.maximum(A - 2.0 * rho * B + rho * rho * C, 0.0) / q
                return self._ar1_objective(S, (self.n - 1) * np.log(q))
        else:
            def obj(rho):
                return self._ar1_objective(*self.ar1_sums(z, rho, valid))
        grid = np.linspace(-RHO_MAX, RHO_MAX, RHO_GRID)
        vals = np.stack([obj(np.full(m, g)) for g in grid], axis=1)
        j = np.argmin(vals, axis=1)
        a, b = grid[np.maximum(j - 1, 0)], grid[np.minimum(j + 1, RHO_GRID - 1)]
        g = (math.sqrt(5.0) - 1.0) / 2.0
        c, d = b - g * (b - a), a + g * (b - a)
        fc, fd = obj(c), obj(d)
        for _ in range(60):  # the bracket shrinks to 0.05 * 0.618^60 ~ 1e-14
            left = fc < fd
            b = np.where(left, d, b)
            a = np.where(left, a, c)
            c2, d2 = b - g * (b - a), a + g * (b - a)
            c, d = c2, d2
            fc, fd = obj(c), obj(d)
        rho = 0.5 * (a + b)
        best = grid[j]  # the grid's end points (|rho| = RHO_MAX) are not inside the bracket's search
        return np.where(obj(best) < obj(rho), best, rho)

    def whiten(self, z, rho, valid=None):
        """(m, n) the whitened rows of z at rho (m,)."""
        rk = self._rho_k(rho, valid)
        e = np.empty_like(z, dtype=float)
        e[:, 0] = z[:, 0]
        e[:, 1:] = (z[:, 1:] - rk * z[:, :-1]) / np.sqrt(1.0 - rk * rk)
        return e

    def jac_w(self, x, idx=None):
        """The Jacobian of the model values as :meth:`jac_pred` gives it, transformed as
        :meth:`fun` transforms the residuals (the same array for white noise)."""
        J = self.jac_pred(x, idx)
        if not self.ar1:
            return J
        if self._last is None or self._last[0] != x.tobytes():
            self.fun(x)
        _, rho, L, valid = self._last
        p = J.shape[1]
        Jw = self.whiten(J.T, np.repeat(rho, p), np.repeat(valid, p, axis=0)).T
        if self.w is not None:  # the row of sqrt(L - L_min): constant in x at the rho of x
            return np.vstack([Jw, np.zeros((1, p))])
        return Jw * math.exp(L / (2 * self.n))

    def jac_pred(self, x, idx=None):
        """d model / d x[idx] (n, len(idx)) by central differences (one-sided at a bound),
        all the shifted sets in one batch; weighted by 1/sigma when sigma is known."""
        idx = range(x.size) if idx is None else idx
        rows, steps = [], []
        for j in idx:
            d = JAC_STEP * max(abs(x[j]), 1.0 if self.free[j] == "h" else 0.1)
            up, dn = min(x[j] + d, self.hi[j]), max(x[j] - d, self.lo[j])
            xu, xd = x.copy(), x.copy()
            xu[j], xd[j] = up, dn
            rows += [xu, xd]
            steps.append(up - dn)
        pred, valid = self.predict(np.array(rows))
        J = np.empty((self.n, len(steps)))
        for c, s in enumerate(steps):
            ok = valid[2 * c] & valid[2 * c + 1]
            J[:, c] = np.where(ok, (pred[2 * c] - pred[2 * c + 1]) / s, 0.0)
        if self.w is not None:
            J *= self.w[:, None]
        return J


def _least_squares(prob, x0, fixed_idx=None, fixed_val=None):
    """Minimise over the free coordinates (all but ``fixed_idx``) from x0; returns
    (x, cost, scipy result)."""
    from scipy.optimize import least_squares

    x0 = np.clip(np.asarray(x0, dtype=float), prob.lo, prob.hi)
    sub = [j for j in range(x0.size) if j != fixed_idx]
    if fixed_idx is not None:
        x0[fixed_idx] = fixed_val

    def full(z):
        x = x0.copy()
        x[sub] = z
        return x

    def fun(z):
        return prob.fun(full(z))

    def jac(z):
        return -prob.jac_w(full(z), sub)

    res = least_squares(fun, x0[sub], jac=jac, bounds=(prob.lo[sub], prob.hi[sub]), method="trf",
                        x_scale="jac", xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=200)
    x = full(res.x)
    return x, float(prob.cost(x[None, :])[0]), res


# --- the fit ------------------------------------------------------------------------------
def _free_tuple(model, free):
    if isinstance(free, str):
        free = (free,)
    try:
        free = tuple(free)
    except TypeError:
        raise ParameterError("free", free, "a sequence of parameter names") from None
    allowed = FIT_PARAMETERS[model]
    for name in free:
        if name not in allowed:
            raise ParameterError("free", name, f"parameters of model {model!r}: " + (", ".join(allowed) or "none"))
    if len(set(free)) != len(free):
        raise ParameterError("free", list(free), "each parameter once")
    return free


def _spec_of(model):
    spec = get_model(model)
    if spec.name not in FIT_PARAMETERS:
        raise ParameterError("model", model, "a model that predicts one theta_T: " + ", ".join(FIT_PARAMETERS)
                             + " (the free-rotating model gives a band, eq 23, not a curve to fit)")
    return spec


def _data_with_loading(data, loading):
    """``data`` as Measured, its loading updated by ``loading`` keywords."""
    if not isinstance(data, Measured):
        return read_measured(data, **loading)
    if not loading:
        return data
    base = {} if "flow" in loading else {k: v for k, v in data.loading.items() if v is not None}
    base.pop("flow_file_sha256", None)
    base.update(loading)
    again = Measured.from_arrays(data.t, **{data.kind: data.values}, sigma=data.sigma, source=data.source, **base)
    return replace(data, loading=again.loading, theta_D=again.theta_D)


def _fixed_values(model, free, data, given):
    """Every parameter of the model: given > the data's metadata > section 4 defaults."""
    from .._solving.solve import DEFAULTS

    out = {}
    for name in FIT_PARAMETERS[model]:
        if name in free:
            continue
        v = given.get(name)
        if v is None:
            v = data.settings.get(name)
        if v is None and name in ("phi", "theta0"):
            v = DEFAULTS[name]
        if v is None and name == "h":
            raise ParameterError("h", None, f"required for model {model!r} when h is not free: "
                                 + V.describe("h"))
        out[name] = v
    return out


def _bounds(model, name, fixed, start):
    """(lo, hi, lo kind, hi kind) in public units; kind "bound" (clipped) or "search" (open)."""
    if name == "h":
        return 0.0, H_MAX, "bound", "search"
    if name == "phi":
        lo = V.PHI_MIN if model != "cosserat" else 0.0
        chi = fixed.get("chi")
        if chi:
            lo = max(lo, float(chi) * (1 + 1e-9) + 1e-9)
        return lo, 90.0, "bound", "bound"
    if name == "theta0":
        return start - 90.0, start + 90.0, "search", "search"
    # chi
    phi = fixed.get("phi")
    hi = 90.0 if phi is None else float(phi) * (1 - 1e-9)
    return 0.0, hi, "bound", "bound"


def _grid(name, lo, hi, n):
    if name == "h":  # h = 0, dense up to 50, then sparse (deep lock: little changes there)
        top = [v for v in (100.0, 200.0, 500.0, 1000.0) if v < hi] + [hi]
        return np.concatenate(([0.0], np.geomspace(0.05, 50.0, n - 1 - len(top)), top))
    if name == "theta0":
        return np.linspace(lo, hi, n, endpoint=False) + (hi - lo) / (2 * n)
    if name == "phi":  # linear, and denser near 0, where 1 / sin(phi) changes fastest
        small = min(max(lo, 0.02), 2.0)
        n_small = n // 8
        lin = np.linspace(max(lo, 2.0), hi, n - n_small + 2)[1:-1]
        return np.concatenate((np.geomspace(small, 2.0, n_small, endpoint=False), lin))
    return np.linspace(lo, hi, n, endpoint=False)


def _axes(free, bounds_pub, total, one=GRID_1D):
    """The grid of each free parameter (internal units): ``one`` points for one, fewer for
    several (at most about ``total`` points in all; at least 4 per parameter)."""
    k = len(free)
    per = one if k == 1 else max(4, int(total ** (1.0 / k)))
    return [np.array([_to_internal(nm, v) for v in _grid(nm, *bounds_pub[nm][:2], per)]) for nm in free]


def _nuisance_axes(free, j, bounds_pub):
    """The grids of the parameters other than j at a profile's points (j's entry unused):
    60 points for one other parameter, at most about PROFILE_GRID_MAX in all."""
    others = [nm for m, nm in enumerate(free) if m != j]
    axes = _axes(others, bounds_pub, PROFILE_GRID_MAX, one=60) if others else []
    axes.insert(j, None)
    return axes


def _to_internal(name, v):
    return float(v) if name == "h" else math.radians(float(v))


def _to_public(name, v):
    return float(v) if name == "h" else math.degrees(float(v))


def _stderr(prob, x, cost):
    """Standard errors (internal units) from the Jacobian at x, and whether J is rank-deficient."""
    k = x.size
    J = prob.jac_w(x)
    dof = prob.n - k
    s2 = 1.0 if prob.w is not None else (cost / dof if dof > 0 else math.nan)
    U, S, Vt = np.linalg.svd(J, full_matrices=False)
    tol = 1e-9 * (S[0] if S.size and S[0] > 0 else 1.0)
    good = S > tol
    inv = np.zeros_like(S)
    inv[good] = 1.0 / S[good] ** 2
    cov = (Vt.T * inv) @ Vt * s2
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    deficient = not good.all()
    if deficient:
        null = Vt[~good]
        se[np.any(np.abs(null) > 1e-6, axis=0)] = math.inf
    return se, deficient


def fit(data, model, free=("h",), *, start=None, level=0.95, intervals=True, multistart=True, errors="auto",
        rho=None, **fixed):
    """Fit the free parameters of one model to a measured series.

    The model is solved at the data's times (compiled Dormand-Prince, tolerance 1e-12)
    and the parameters minimise the weighted sum of squared residuals, each residual
    data - model taken modulo 180 deg (wrapped to (-90, 90]): theta_T is an axis, and the
    theta_T of a slipping model turns through whole half-turns. With each point's sigma
    given, the likelihood is Gaussian with those sigmas; without, with one common sigma
    estimated. Degrees at this boundary; the optimiser works in radians inside.

    Parameters
    ----------
    data : Measured, str, path-like or bytes
        The series (:func:`rpam.read_measured` reads a file, its text or bytes).
    model : str
        ``coaxial``, ``double-shearing``, ``revised-double-shearing`` or ``cosserat``.
    free : sequence of str
        The parameters to fit, among those the model has: ``h`` [-] (revised),
        ``phi`` [deg], ``theta0`` [deg] (the rate models) and ``chi`` [deg] (dilatant
        forms). Default ``("h",)``; ``()`` evaluates the model without fitting.
    start : Mapping, optional
        Start values of free parameters (public units). The fit also starts from the best
        points of a grid over each parameter's range unless ``multistart`` is False;
        without ``start`` it starts from the grid only.
    level : float
        Confidence level of the profile intervals, 0 < level < 1 (default 0.95).
    intervals : bool
        Compute the profile-likelihood intervals (default True; False labels them
        ``not computed``, faster).
    multistart : bool
        Also start from the best grid points (default True).
    errors : {"auto", "white", "ar1"}
        The error model of the likelihood. ``"white"``: independent Gaussian errors (the
        least squares above). ``"ar1"``: consecutive errors correlated, e_k = rho e_(k-1) +
        innovation (rho ** (dt / median dt) at uneven spacing), the exact Gaussian AR(1)
        likelihood with the first point's stationary variance; rho in [-0.999, 0.999] is
        estimated with the parameters and maximised out of every profile, and counts in k.
        ``"auto"`` (default): the white-noise fit, kept as it is unless the lag-1
        autocorrelation of its residuals is significantly positive (r1 > 1.645 / sqrt(n)), then
        the AR(1) fit. The result reports the autocorrelation, the effective sample size and a
        one-line ``warning``.
    rho : float, optional
        Hold the AR(1) coefficient at this value, -0.999 <= rho <= 0.999, instead of
        estimating it (implies ``errors="ar1"``; k does not count it). :func:`compare` holds
        one rho for every model.
    **fixed
        Values of the parameters held fixed, as in :func:`rpam.solve`: ``phi``, ``h``,
        ``theta0``, ``chi`` [deg except h] (default: the data's metadata, else the section
        4 settings phi = 35, theta0 = 45); and loading keywords (``flow``, ``A``, ``omega``,
        ...), which replace the data's loading.

    Returns
    -------
    FitResult
        Immutable: estimates, standard errors, intervals, residuals, RMS, AIC, BIC, the
        best-fit :class:`rpam.Result`, convergence and a message.

    Raises
    ------
    ParameterError
        For a bad file or value: one line naming it and what is allowed.

    Notes
    -----
    Standard errors are sqrt(diag(s^2 (J^T J)^-1)), J the Jacobian of the weighted
    model values (central differences), s^2 = 1 with sigma known, else the residual
    variance sum r^2 / (n - p). The intervals are profile likelihood: with sigma known,
    the values where chi2 (minimised over the other free parameters) exceeds its minimum
    by the chi-square(1) quantile (3.84 at 95 %); with sigma estimated, where the
    likelihood-ratio statistic with sigma maximised out, n ln(S/S_min) (S the sum of
    squared residuals), exceeds it. Each end is found by stepping out from the estimate
    (doubling steps from one standard error) until the statistic crosses, then Brent's
    root search; an end that reaches a bound is labelled (see :class:`Interval`).

    Under an isochoric flow theta_T depends on h, phi and chi only through the
    coefficient c = -h cos(chi) / (2 sin(phi - chi)) of eq (25b) (c = cos(chi) / (2 sin(phi -
    chi)) for double-shearing, sin(phi - chi) / cos(chi) for the Cosserat-type model): at
    most one of them can be fitted; with two free their intervals come out open.

    Examples
    --------
    >>> import numpy as np
    >>> from rpam import Measured, fit, solve
    >>> r = solve("revised-double-shearing", phi=35, h=2, n_points=201)
    >>> noisy = np.asarray(r.theta_T) + np.random.default_rng(1).normal(0, 1, 201)
    >>> m = Measured.from_arrays(r.t, theta_T=noisy, sigma=1.0)
    >>> f = fit(m, "revised-double-shearing", free=["h"], phi=35)
    >>> print(f.estimate_text("h"), f.interval_text("h"))
    h = 2.0037 interval = [1.9948, 2.0126]
    """
    from scipy.stats import chi2 as chi2_dist

    from .._solving.solve import solve

    loading = {k: fixed.pop(k) for k in list(fixed) if k in LOADING_KEYWORDS}
    unknown = sorted(set(fixed) - {"phi", "h", "theta0", "chi"})
    if unknown:
        raise ParameterError(unknown[0], fixed[unknown[0]], "a model parameter (phi, h, theta0, chi) "
                             "or a loading keyword (" + ", ".join(LOADING_KEYWORDS) + ")")
    spec = _spec_of(model)
    model = spec.name
    free = _free_tuple(model, free)
    level = V.real_scalar("level", level)
    if not 0.0 < level < 1.0:
        raise ParameterError("level", level, "0 < level < 1")
    errors = _errors(errors)
    if rho is not None:
        rho = V.real_scalar("rho", rho)
        if not -RHO_MAX <= rho <= RHO_MAX:
            raise ParameterError("rho", rho, f"-{RHO_MAX:g} <= rho <= {RHO_MAX:g} (the AR(1) coefficient)")
        if errors == "white":
            raise ParameterError("errors", errors, "'ar1' or 'auto' when rho is given (an AR(1) coefficient)")
        errors = "ar1"
    rho_fixed = rho
    data = _data_with_loading(data, loading)
    for name in free:
        if fixed.get(name) is not None:
            raise ParameterError(name, fixed[name], f"either free or fixed: {name} is in free")
    fixed_v = _fixed_values(model, free, data, fixed)
    start = dict(start or {})
    for name in start:
        if name not in free:
            raise ParameterError("start", name, "start values of free parameters: " + (", ".join(free) or "none"))
    n_est = len(free) + (0 if data.sigma is not None else 1) + (1 if errors == "ar1" and rho is None else 0)
    if data.n <= n_est:
        raise ParameterError("data", data.source, f"more than {n_est} points to fit {n_est} parameter(s)",
                             f"it has {data.n}")

    # the center of theta0: its start, else the data at t = 0, else the fixed default
    th0_center = start.get("theta0")
    if th0_center is None and "theta0" in free:
        if data.t[0] == 0.0:
            th0_center = float(data.theta_T[0])
        else:
            th0_center = data.settings.get("theta0")
            th0_center = 45.0 if th0_center is None else th0_center
    th0_center = V.in_range("theta0", th0_center) if th0_center is not None else None
    bounds_pub = {name: _bounds(model, name, fixed_v, th0_center) for name in free}

    # validate every value as rpam.solve does (one line naming the parameter)
    probe = dict(fixed_v)
    for name in free:
        lo, hi, _, _ = bounds_pub[name]
        v = start.get(name)
        if v is not None:
            v = V.real_scalar(name, v)
            if not lo <= v <= hi:
                raise ParameterError(name, v, f"a start inside {lo:g} <= {name} <= {hi:g}")
        probe[name] = v if v is not None else (th0_center if name == "theta0" else
                                               (2.0 if name == "h" else 0.5 * (lo + hi)))
    solve_loading = _solve_loading(data.loading)
    t_last = float(data.t[-1])
    solve(model, **_solve_params(model, probe), **solve_loading, t_end=t_last, n_points=2)
    fl, _, _ = build_flow(solve_loading["flow"], defaults=_defaults(), isochoric=True,
                          **{k: v for k, v in solve_loading.items() if k != "flow"})

    def run(ar1, start):
        """The fit with white noise (ar1 False: the least squares of before, bit for bit) or
        the AR(1) error model."""
        prob = _Problem(data, spec, fl, free, fixed_v,
                        [(_to_internal(nm, b[0]), _to_internal(nm, b[1])) for nm, b in bounds_pub.items()])
        prob.ar1 = ar1
        prob.rho_fixed = rho_fixed
        notes = []
        q = float(chi2_dist.ppf(level, 1))
        known = data.sigma is not None
        x, cost, res = np.zeros(0), None, None
        converged, opt_msg = True, "nothing to fit: the model has no free parameter"
        profiles = {}
        ivs = {}
        if free:
            x, cost, res = _optimise(prob, free, start, multistart, bounds_pub)
            converged = bool(res.status > 0)
            opt_msg = res.message
            for attempt in range(MAX_RESTARTS + 1):
                if not intervals:
                    break
                better = None
                profiles, ivs = {}, {}
                se, _ = _stderr(prob, x, cost)
                for j, name in enumerate(free):
                    out = _profile(prob, j, x, cost, se[j], q, known, bounds_pub[name], name, level,
                                   _nuisance_axes(free, j, bounds_pub))
                    if out[0] == "better":
                        better = out[1]
                        break
                    ivs[name], profiles[name] = out[1], out[2]
                if better is None:
                    break
                x2, c2, res2 = _least_squares(prob, better)
                if c2 < cost:
                    x, cost, res = x2, c2, res2
                    opt_msg = res.message
                if attempt == MAX_RESTARTS:
                    converged = False
                    notes.append("the profile keeps finding better fits: the likelihood is rugged (several "
                                 "minima); the estimate may not be the best")
        if not free:
            cost = float(prob.cost(np.zeros((1, 0)))[0])
        else:  # an estimate within round-off of a bound is the bound (0, not 4e-20)
            tol = 1e-10 * np.maximum(1.0, np.abs(prob.lo)), 1e-10 * np.maximum(1.0, np.abs(prob.hi))
            snapped = np.where(x - prob.lo <= tol[0], prob.lo, np.where(prob.hi - x <= tol[1], prob.hi, x))
            if not np.array_equal(snapped, x):
                c2 = float(prob.cost(snapped[None, :])[0])
                if c2 <= cost + 1e-9 * max(1.0, cost):
                    x, cost = snapped, c2
        se, deficient = _stderr(prob, x, cost) if free else (np.zeros(0), False)
        if not intervals or not free:
            ivs = {name: Interval(math.nan, math.nan, "not computed", "not computed", level,
                                  bounds_pub[name][0], bounds_pub[name][1]) for name in free}

        # --- the numbers of the fit ----------------------------------------------------------
        r, pred, valid = prob.residuals(x[None, :])
        r, pred, valid = r[0], pred[0], valid[0]
        n = prob.n
        sse = float(np.sum(r * r))
        k = len(free) + (0 if known else 1) + (1 if ar1 and rho_fixed is None else 0)
        z = r / data.sigma if known else r
        r1 = _lag1(z)
        rho = math.nan
        if ar1:
            rho_a = prob.rho_of(z[None, :], valid[None, :])
            rho = float(rho_a[0])
            S_e, L_e = (float(v[0]) for v in prob.ar1_sums(z[None, :], rho_a, valid[None, :]))
        if known:
            chi2v = float(np.sum((r / data.sigma) ** 2))
            base = S_e + L_e if ar1 else chi2v
            m2ll = base + float(np.sum(np.log(2 * math.pi * data.sigma ** 2)))
            sigma = math.sqrt(chi2v / (n - len(free))) if n > len(free) else math.nan
            statistic = (f"delta chi2 <= {q:.3f} (chi-square(1) at {level:g}; sigma given per point)" if not ar1 else
                         f"delta(-2 log L) <= {q:.3f} (likelihood ratio with the AR(1) rho maximised out, "
                         f"chi-square(1) at {level:g}; sigma given per point)")
        else:
            chi2v = None
            var = max((S_e if ar1 else sse) / n, VAR_FLOOR)
            m2ll = n * math.log(2 * math.pi * var) + n + (L_e if ar1 else 0.0)
            sigma = math.sqrt(sse / (n - len(free))) if n > len(free) else math.nan
            statistic = (f"n ln(S/S_min) <= {q:.3f} (likelihood ratio with sigma estimated, chi-square(1) "
                         f"at {level:g}; S = sum of squared residuals)" if not ar1 else
                         f"n ln(S/S_min) <= {q:.3f} (likelihood ratio with sigma and the AR(1) rho maximised "
                         f"out, chi-square(1) at {level:g}; S = sum of squared whitened residuals x "
                         f"(prod (1 - rho_k^2))^(1/n))")
        n_eff = _n_effective(n, rho if ar1 else r1)
        estimates = {name: _to_public(name, x[j]) for j, name in enumerate(free)}
        stderr = {name: (math.degrees(se[j]) if name in _ANGLES else float(se[j])) for j, name in enumerate(free)}

        # --- notes ---------------------------------------------------------------------------
        coupled = [p for p in free if p in ("h", "phi", "chi")]
        if len(coupled) > 1:
            how = {"rate": "c = -h cos(chi) / (2 sin(phi - chi)) (eq 25b)" if spec.uses_h else
                   "c = cos(chi) / (2 sin(phi - chi)) (eq 17b)",
                   "explicit": "sin(phi - chi) / cos(chi) (eq 34b with chi)"}[spec.kind]
            notes.append(f"{', '.join(coupled)} are not separately identifiable: theta_T depends on them only "
                         f"through {how}")
        elif deficient:
            notes.append("the Jacobian is rank-deficient: some parameters are not identifiable from these data")
        for j, name in enumerate(free):
            lo, hi = prob.lo[j], prob.hi[j]
            if x[j] <= lo + 1e-9 * max(1.0, abs(lo)) or x[j] >= hi - 1e-9 * max(1.0, abs(hi)):
                notes.append(f"{name} is at its bound {_to_public(name, lo if x[j] <= lo + 1e-9 * max(1, abs(lo)) else hi):g}")
        if not valid.all():
            notes.append(f"{int((~valid).sum())} of {n} points have no real solution of the model (residual 90 deg)")
        if spec.kind == "rate" and np.any(np.abs(prob.coefficient(x[None, :])) >= prob.c_max):
            notes.append("the coefficient reached the work bound of an adaptive solve and was held there")
        if ar1 and abs(rho) >= RHO_MAX * (1 - 1e-9):
            notes.append(f"the AR(1) rho is at its bound {math.copysign(RHO_MAX, rho):g}: the residuals drift "
                         "rather than scatter about the model")
        message = "; ".join([str(opt_msg)] + notes)

        # --- the best-fit Result -------------------------------------------------------------
        params = dict(fixed_v)
        params.update(estimates)
        uniform = data.n >= 2 and data.t[0] == 0.0 and np.allclose(
            data.t, np.linspace(0.0, t_last, data.n), rtol=0, atol=1e-9 * max(1.0, t_last))
        n_points = data.n if uniform and data.n <= V.LIMITS["n_points"][1] else 2001
        try:
            best = solve(model, **_solve_params(model, params), **solve_loading, t_end=t_last, n_points=n_points)
        except ParameterError as exc:  # pragma: no cover - the work bound at a clipped coefficient
            best = None
            message += f"; no best-fit Result: {exc}"
        return FitResult(
            model=model, free=free, estimates=estimates, stderr=stderr, intervals=ivs,
            parameters=_solve_params(model, params), fixed=fixed_v, loading=data.loading, data=data,
            fitted=pred, residuals=r, valid=valid, n=n, k=k, sigma_known=known, sigma=sigma, chi2=chi2v,
            sse=sse, rms=math.sqrt(sse / n), log_likelihood=-0.5 * m2ll, aic=m2ll + 2 * k,
            bic=m2ll + k * math.log(n), level=level, statistic=statistic, converged=converged, message=message,
            result=best, nfev=prob.nfev, profiles=profiles, errors="ar1" if ar1 else "white", rho=rho,
            autocorrelation=r1, n_effective=n_eff,
        )

    if errors == "white":
        out = run(False, start)
    elif errors == "ar1":
        out = run(True, start)
    else:
        white = run(False, start)
        if _correlated(white):
            out = run(True, {**white.estimates, **start} if free else start)
            return replace(out, warning=_warning(out, white))
        out = white
    return replace(out, warning=_warning(out))


def _errors(errors):
    if errors not in ERRORS:
        raise ParameterError("errors", errors, "one of " + ", ".join(repr(e) for e in ERRORS))
    return errors


def _lag1(z):
    """The lag-1 autocorrelation of the residuals z, sum z_k z_(k-1) / sum z_k^2 (not centred:
    an offset of every residual is a correlation too); nan for fewer than 2 or all zero."""
    z = np.asarray(z, dtype=float)
    den = float(np.sum(z * z))
    if z.size < 2 or den == 0.0:
        return math.nan
    return float(np.sum(z[1:] * z[:-1]) / den)


def _n_effective(n, rho):
    """n (1 - rho) / (1 + rho) for rho > 0 (the sample size of independent points that pins
    a mean down as well), else n."""
    if not math.isfinite(rho) or rho <= 0.0:
        return float(n)
    return float(n * (1.0 - rho) / (1.0 + rho))


def _significant(r1, n):
    """Is a lag-1 autocorrelation r1 of n white residuals significantly positive (one-sided,
    AUTO_ALPHA: r1 > 1.645 / sqrt(n))? A negative one makes the white-noise interval too wide,
    not too narrow, and is left to errors="ar1"."""
    from scipy.stats import norm

    return math.isfinite(r1) and r1 > float(norm.ppf(1.0 - AUTO_ALPHA)) / math.sqrt(n)


def _correlated(f):
    """Does the white-noise fit ``f`` show correlated residuals (beyond the integrator's round-off)?"""
    return f.rms > NOISE_FLOOR_DEG and _significant(f.autocorrelation, f.n)


def _warning(f, white=None):
    """The one line that says when correlated residuals make the white-noise interval
    unreliable ("" when they do not). ``white``: the white-noise fit that made ``f`` (AR(1))
    be chosen, whose residuals are then the ones described."""
    src = f if white is None else white
    if not _correlated(src):
        return ""
    what = (f"residuals correlated (lag-1 autocorrelation {src.autocorrelation:.2f}, effective sample size "
            f"{src.n_effective:.0f} of {src.n})")
    if f.errors == "white":
        return what + ": the white-noise interval is too narrow; use errors='ar1' (--errors ar1)"
    line = (what + f": the white-noise interval is unreliable; the intervals use the AR(1) error model "
            f"(rho = {f.rho:.3f})")
    if abs(f.rho) >= RHO_MAX * (1 - 1e-9):
        line += "; rho is at its bound: the residuals drift (a misfit), the interval is unreliable either way"
    elif f.n_effective < N_EFF_FEW:
        line += f"; with fewer than {N_EFF_FEW} effective points even that interval is approximate"
    return line


def _defaults():
    from .._solving.solve import DEFAULTS

    return DEFAULTS


def _solve_params(model, params):
    """The model keyword arguments of rpam.solve (only those the model takes)."""
    keys = {"coaxial": (), "cosserat": ("phi", "chi"), "double-shearing": ("phi", "theta0", "chi"),
            "revised-double-shearing": ("phi", "h", "theta0", "chi")}[model]
    return {k: (None if params.get(k) is None else float(params[k])) for k in keys}


def _optimise(prob, free, start, multistart, bounds_pub):
    """The robust start (a grid in one batch) and local least squares from the best points."""
    k = len(free)
    starts, start_costs, skip = [], [], None
    if start:
        x0 = []
        for j, name in enumerate(free):
            v = start.get(name)
            if v is None:  # not given: the middle of the range (h: 2)
                lo, hi = prob.lo[j], prob.hi[j]
                v = _to_public(name, 0.5 * (lo + hi)) if name != "h" else 2.0
            x0.append(_to_internal(name, v))
        starts.append(np.array(x0))
        start_costs.append(None)
    if multistart or not start:
        axes = _axes(free, bounds_pub, GRID_MAX)
        G = np.array(np.meshgrid(*axes, indexing="ij")).reshape(k, -1).T
        costs = prob.cost(G, GRID_TOL)
        order = np.argsort(costs, kind="stable")
        if k == 1:  # the local minima of the grid, best first
            c = costs
            is_min = np.r_[True, c[1:] <= c[:-1]] & np.r_[c[:-1] <= c[1:], True]
            order = [o for o in order if is_min[o]]
        for o in list(order)[:N_STARTS]:
            starts.append(G[o].copy())
            start_costs.append(float(costs[o]))
    best = None
    for x0, c0 in zip(starts, start_costs):
        if skip is not None and c0 is not None and _statistic(prob, c0, best[1]) > skip:
            continue  # a grid point far worse than the fit found: its basin cannot win
        x, c, res = _least_squares(prob, x0)
        if best is None or c < best[1] - 1e-12 * max(1.0, abs(best[1])):
            best = (x, c, res)
        if c0 is not None and skip is None:
            # a grid point whose statistic exceeds the best fit by more than a few times what
            # the local fit gained on the best grid point (plus 25) is not refined
            skip = 4.0 * max(_statistic(prob, c0, c), 0.0) + 25.0
    return best


def _statistic(prob, c, c_min):
    """The profile statistic of cost c against c_min: delta chi2, or n ln(S/S_min)."""
    if prob.w is not None:
        return c - c_min
    return prob.n * math.log(max(c, VAR_FLOOR) / max(c_min, VAR_FLOOR))


def _profile(prob, j, x_hat, cost_min, se, q, known, bounds, name, level, axes):
    """The interval of parameter j: ("ok", Interval, (values, statistic)) or ("better", x).
    ``axes``: the grid of each free parameter (internal units), for the nuisance starts."""
    from scipy.optimize import brentq

    k = x_hat.size
    lo_b, hi_b, lo_kind, hi_kind = bounds
    lo_i, hi_i = prob.lo[j], prob.hi[j]
    pts = {float(x_hat[j]): 0.0}
    inside = {float(x_hat[j]): x_hat.copy()}  # the profile's points below the threshold

    def stat_of(c):
        return _statistic(prob, c, cost_min)

    class Better(Exception):
        pass

    def prof(v):
        if k == 1:
            xx = x_hat.copy()
            xx[j] = v
            c = float(prob.cost(xx[None, :])[0])
        else:  # minimise over the others: from the nearest point inside, and from the best of a grid
            near = min(inside, key=lambda u: abs(u - v))
            xx, c, _ = _least_squares(prob, inside[near], fixed_idx=j, fixed_val=v)
            if stat_of(c) >= q:  # outside? make sure from the best points of a grid of the others
                G = np.array(np.meshgrid(*[[v] if m == j else axes[m] for m in range(k)], indexing="ij"))
                G = G.reshape(k, -1).T
                costs = prob.cost(G, GRID_TOL)
                for g in np.argsort(costs, kind="stable")[:2]:
                    x2, c2, _ = _least_squares(prob, G[g], fixed_idx=j, fixed_val=v)
                    if c2 < c:
                        xx, c = x2, c2
        s = stat_of(c)
        pts[float(v)] = s
        if k > 1 and s < q:
            inside[float(v)] = xx
        if s < -PROFILE_BETTER:
            raise Better(xx)
        return s

    def side(sign):
        bound = hi_i if sign > 0 else lo_i
        kind = hi_kind if sign > 0 else lo_kind
        xh = float(x_hat[j])
        if abs(bound - xh) <= 1e-12 * max(1.0, abs(xh)):
            return bound, "clipped" if kind == "bound" else "open"
        d = se if (math.isfinite(se) and se > 0) else 1e-3 * max(abs(xh), 1.0 if name == "h" else 0.1)
        d = max(d, 1e-9 * max(abs(xh), 1.0))
        prev = xh
        for _ in range(80):
            v = xh + sign * d
            v = min(v, bound) if sign > 0 else max(v, bound)
            s = prof(v)
            if s >= q:
                xtol = max(1e-4 * (se if math.isfinite(se) and se > 0 else abs(v - prev)), 1e-14)
                root = brentq(lambda u: prof(u) - q, min(prev, v), max(prev, v), xtol=xtol, rtol=1e-10)
                return root, "closed"
            if v == bound:
                return bound, "clipped" if kind == "bound" else "open"
            prev = v
            d *= 2.0
        return prev, "open"  # pragma: no cover - 80 doublings reach any bound

    try:
        low, low_lab = side(-1)
        high, high_lab = side(+1)
    except Better as b:
        return "better", b.args[0]
    low_p = -math.inf if low_lab == "open" else _to_public(name, low)
    high_p = math.inf if high_lab == "open" else _to_public(name, high)
    xs = np.array(sorted(pts))
    ss = np.array([pts[v] for v in xs])
    xs_p = np.degrees(xs) if name in _ANGLES else xs
    return "ok", Interval(low_p, high_p, low_lab, high_lab, level, lo_b, hi_b), (xs_p, ss)


# --- comparing models ---------------------------------------------------------------------
def compare(data, models=None, *, free=None, intervals=False, level=0.95, errors="auto", **fixed):
    """Fit several models to one series and rank them by AIC, with Akaike weights.

    The coaxial model (theta_T = theta_D, no parameter) is the baseline: it is always
    fitted, and the table says of every other model whether its AIC is lower.

    Parameters
    ----------
    data : Measured, str, path-like or bytes
        The series (read by :func:`rpam.read_measured` unless a Measured).
    models : sequence of str, optional
        Default :data:`COMPARE_MODELS`: coaxial, double-shearing, revised-double-shearing,
        cosserat.
    free : sequence of str or Mapping, optional
        What to fit: None, each model's :data:`FIT_DEFAULT_FREE` (double-shearing and
        Cosserat-type: phi; revised: h); a sequence, those of its names each model has;
        a mapping, model name -> sequence.
    intervals : bool
        Compute each fit's profile intervals (default False: the ranking needs none).
    level : float
        Confidence level of the intervals.
    errors : {"auto", "white", "ar1"}
        The error model of every fit (one for all, so that the AICs compare): ``"white"``,
        ``"ar1"`` (as in :func:`fit`), or ``"auto"`` (default): white noise unless the
        residuals of the model ranked first with white noise have a significant lag-1
        autocorrelation, then every model is fitted again with AR(1) errors and ranked so.
    **fixed
        As in :func:`fit`; each model receives the parameters it has.

    Returns
    -------
    Comparison
        The fits, best first, with delta AIC and Akaike weights.

    Raises
    ------
    ParameterError
        For a bad file, model name or value.

    Notes
    -----
    AIC = -2 log L + 2 k, k the number of estimated parameters (one more for every model
    when sigma is estimated, which changes no difference); the Akaike weight of model m is
    exp(-delta_m / 2) / sum_j exp(-delta_j / 2), delta_m = AIC_m - min AIC.
    """
    loading = {k: fixed.pop(k) for k in list(fixed) if k in LOADING_KEYWORDS}
    errors = _errors(errors)
    data = _data_with_loading(data, loading)
    if models is None:
        models = COMPARE_MODELS
    if isinstance(models, str):
        models = (models,)
    names = []
    for m in models:
        spec = _spec_of(m)
        if spec.name not in names:
            names.append(spec.name)
    if COMPARE_BASELINE not in names:
        names.insert(0, COMPARE_BASELINE)
    def fit_all(err, starts=None, rho=None):
        fits = []
        for m in names:
            if free is None:
                fr = FIT_DEFAULT_FREE[m]
            elif isinstance(free, Mapping):
                fr = free.get(m, FIT_DEFAULT_FREE[m])
            else:
                fr = tuple(p for p in ((free,) if isinstance(free, str) else free) if p in FIT_PARAMETERS[m])
            kw = {p: v for p, v in fixed.items() if p in FIT_PARAMETERS[m] and p not in fr}
            st = None if starts is None or not fr else dict(starts[m])
            fits.append(fit(data, m, fr, intervals=intervals, level=level, errors=err, start=st, rho=rho, **kw))
        fits.sort(key=lambda f: f.aic)
        return fits

    fits = fit_all("white")
    white, warning = fits[0], _warning(fits[0])
    rho_c, rho_model = math.nan, ""
    if errors == "ar1" or (errors == "auto" and _correlated(white)):
        # one error model for every model: the rho of the AR(1) fit of the model ranked first (with
        # white noise; again with the first at that rho if it differs), held for all. A rho of
        # each model's own would let a model's drifting misfit pass for noise (the coaxial model's
        # lag, rho -> 1), and the AICs would then compare error models rather than models.
        starts = {f.model: f.estimates for f in fits}
        for _ in range(2):
            src = fits[0]
            kw = {p: v for p, v in fixed.items() if p in FIT_PARAMETERS[src.model] and p not in src.free}
            joint = fit(data, src.model, src.free, intervals=False, level=level, errors="ar1",
                        start=dict(starts[src.model]) if src.free else None, **kw)
            if rho_model and abs(joint.rho - rho_c) <= 1e-3:
                break
            rho_c, rho_model = joint.rho, src.model
            fits = fit_all("ar1", starts, rho=rho_c)
            if fits[0].model == rho_model:
                break
        if errors == "auto":
            warning = (f"{white.model} (first with white noise): residuals correlated (lag-1 autocorrelation "
                       f"{white.autocorrelation:.2f}, effective sample size {white.n_effective:.0f} of {white.n}): "
                       f"the white-noise ranking and intervals are unreliable; every model is fitted and ranked "
                       f"with the AR(1) error model, rho = {rho_c:.3f} (of {rho_model}) held for all")
        else:
            warning = ""
    elif warning:
        warning = f"{white.model}: {warning}"
    a0 = fits[0].aic
    delta = tuple(f.aic - a0 for f in fits)
    ew = np.exp(-0.5 * np.array(delta))
    weights = tuple(float(w) for w in ew / ew.sum())
    return Comparison(fits=tuple(fits), baseline=COMPARE_BASELINE, delta_aic=delta, weights=weights,
                      errors=fits[0].errors, warning=warning, rho=rho_c, rho_model=rho_model)
