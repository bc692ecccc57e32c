"""``rpam fit DATA.csv ...``: fit a model to a measured series, or rank the models on it."""

from __future__ import annotations

import sys

from .solve import add_flow_arguments
from .._fitting.fit import COMPARE_MODELS, ERRORS, FIT_PARAMETERS, compare, fit
from .._fitting.measured import LOADING_KEYWORDS, read_measured
from .._solving.validate import ParameterError

_PARAMS = ("h", "phi", "theta0", "chi")


def add_parser(sub):
    p = sub.add_parser(
        "fit",
        help="fit a model to measured theta_T(t) or i(t), or rank the models (--compare)",
        description="Fit the free parameters of one model to a measured series (a CSV with t_s and "
        "theta_T_deg or i_deg, optionally sigma_deg), with 95 %% profile-likelihood intervals; or, "
        "with --compare, fit several models and rank them by AIC against the coaxial baseline. "
        "Residuals are taken modulo 180 deg. The loading comes from the file's rpam metadata "
        "(an `rpam solve` output), else from the flow flags, which also override the metadata. "
        "Prints each estimate and its interval first ('h = 1.93', 'interval = [1.88, 1.98]'), then the "
        "rest: the residuals' lag-1 autocorrelation, the effective sample size and the error model "
        "(--errors), and a 'warning = ...' line when correlated residuals make the white-noise "
        "interval unreliable. "
        "Angles in degrees.",
    )
    p.add_argument("data", metavar="DATA", help="the measured CSV file")
    p.add_argument("--model", choices=list(FIT_PARAMETERS), metavar="MODEL",
                   help="the model to fit: " + ", ".join(FIT_PARAMETERS) + " (required without --compare)")
    p.add_argument("--free", action="append", choices=list(_PARAMS), metavar="PARAM",
                   help="a parameter to fit (repeat for several): h, phi, theta0, chi where the model has "
                   "them (default: h for revised-double-shearing, phi for double-shearing and cosserat)")
    p.add_argument("--compare", action="store_true", help="fit several models and print the ranking table")
    p.add_argument("--models", nargs="+", choices=list(FIT_PARAMETERS), metavar="MODEL",
                   help="the models of --compare (default: " + " ".join(COMPARE_MODELS) + "; coaxial is "
                   "always added as the baseline)")
    p.add_argument("--column", choices=("theta_T", "i"),
                   help="which measured angle to read when the file has both (default: theta_T)")
    p.add_argument("--start", action="append", metavar="PARAM=VALUE",
                   help="a start value of a free parameter, e.g. h=3 (repeatable; a grid of starts is "
                   "used as well)")
    p.add_argument("--level", type=float, default=0.95, help="confidence level of the intervals (default: 0.95)")
    p.add_argument("--errors", choices=ERRORS, default="auto",
                   help="the error model of the likelihood: white (independent errors), ar1 (consecutive "
                   "errors correlated, rho estimated with the parameters) or auto (default: ar1 when the "
                   "white-noise fit's residuals have a significant lag-1 autocorrelation, else white); "
                   "the output gives the autocorrelation, the effective sample size and a warning line")
    p.add_argument("--phi", type=float, help="fixed angle of internal friction [deg] (default: the file's "
                   "metadata, else 35)")
    p.add_argument("--h", type=float, help="fixed h of revised-double-shearing [-] (default: the file's metadata)")
    p.add_argument("--theta0", type=float, help="fixed theta_T^0 [deg] (default: the file's metadata, else 45)")
    p.add_argument("--chi", type=float, help="fixed angle of dilatancy [deg] (default: the file's metadata, else none)")
    add_flow_arguments(p, flow_default=None,
                       flow_help="flow (default: the file's metadata, else rpam), as in rpam solve")
    p.add_argument("--json", action="store_true", help="print the result as JSON instead of text")
    p.add_argument("-o", "--output", metavar="FILE",
                   help="write the CSV of data and fit (with --compare: the ranking table)")
    p.add_argument("--png", metavar="FILE", help="write a figure of data, fit and residuals (needs matplotlib)")
    p.set_defaults(run=run)


def _starts(items):
    out = {}
    for item in items or ():
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or name not in _PARAMS:
            raise ParameterError("start", item, "PARAM=VALUE with PARAM one of " + ", ".join(_PARAMS))
        try:
            out[name] = float(value)
        except ValueError:
            raise ParameterError("start", item, f"a number after {name}=") from None
    return out


def run(args):
    loading = {k: getattr(args, k) for k in LOADING_KEYWORDS if getattr(args, k) is not None}
    fixed = {k: getattr(args, k) for k in _PARAMS if getattr(args, k) is not None}
    data = read_measured(args.data, column=args.column, **loading)
    if args.compare:
        if args.start:
            raise ParameterError("start", args.start[0], "only without --compare")
        out = compare(data, models=args.models, free=args.free, level=args.level, errors=args.errors, **fixed)
    else:
        if args.model is None:
            raise ParameterError("model", None, "required without --compare: one of " + ", ".join(FIT_PARAMETERS))
        if args.models:
            raise ParameterError("models", args.models, "only with --compare")
        from .._fitting.fit import FIT_DEFAULT_FREE

        free = tuple(args.free) if args.free else FIT_DEFAULT_FREE[args.model]
        out = fit(data, args.model, free, start=_starts(args.start) or None, level=args.level, errors=args.errors,
                  **fixed)
    text = out.to_json() + "\n" if args.json else out.summary() + "\n"
    if args.output:
        out.to_csv(args.output)
    if args.png:
        from .._plotting.fit import plot_fit
        from .._plotting.figures import save_png

        try:
            fig = plot_fit(out)
        except ImportError:
            raise ParameterError("png", args.png, "matplotlib installed: pip install 'rpam[plot]'") from None
        save_png(fig, args.png)
    sys.stdout.write(text)
    sys.stdout.flush()
    return 0
