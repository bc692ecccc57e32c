"""``rpam lockmap``: the dimensionless lock map as CSV (and PNG), or where one model sits on it."""

from __future__ import annotations

import sys

from .main import fmt_default
from .._analysis.lockmap import LOCK_WINDOW, lock_map, where
from .._solving.solve import DEFAULTS
from .._solving.validate import ParameterError, describe


def add_parser(sub):
    p = sub.add_parser(
        "lockmap",
        help="rotation number and mean i over the (a, b) plane, or where a model sits on it",
        description="Under the designed field the rate models reduce to du/dtau = 1 + a cos u "
        "- b cos tau with b = A/omega, a = b h/sin(phi) (revised) or -b/sin(phi) "
        "(double-shearing); see docs/theory.md. Without --where: the map over a grid as CSV "
        "(a,b,rho,rho_err,mean_i_deg,mean_i_err_deg,locked; '#' metadata lines), and a PNG with --png. "
        "With --where MODEL: print a, b, rho, locked or slipping, and the mean i.",
    )
    p.add_argument("--where", metavar="MODEL", choices=["double-shearing", "revised-double-shearing"],
                   help="double-shearing or revised-double-shearing: print where it sits")
    p.add_argument("--phi", type=float, help="with --where: angle of internal friction [deg]")
    p.add_argument("--h", type=float, help="with --where revised-double-shearing: h [-]")
    p.add_argument("--chi", type=float, help="with --where: angle of dilatancy [deg], 0 <= chi < phi "
                   "(enters through a; the (a, b) map is the same for every chi)")
    p.add_argument("--A", type=float, dest="A",
                   help=f"with --where: RPAM rate amplitude [1/s] (default: {fmt_default(DEFAULTS['A'])})")
    p.add_argument("--omega", type=float,
                   help=f"with --where: RPAM axis rotation rate [rad/s] (default: "
                   f"{fmt_default(DEFAULTS['omega'])})")
    p.add_argument("--a-range", type=float, nargs=2, metavar=("LO", "HI"), default=(-3.0, 3.0),
                   help="range of a [-] (default: -3 3)")
    p.add_argument("--b-range", type=float, nargs=2, metavar=("LO", "HI"), default=(0.0, 2.0),
                   help="range of b = A/omega [-] (default: 0 2)")
    p.add_argument("--n", type=int, nargs="+", metavar="N", default=[101],
                   help="grid points per axis, or N_A N_B (default: 101)")
    p.add_argument("--theta0", type=float, default=45.0,
                   help="theta_T^0 [deg] of the mean i (default: 45)")
    p.add_argument("--window", type=float, nargs=2, metavar=("LO", "HI"), default=LOCK_WINDOW,
                   help="rotation window [deg] of the mean i (default: 120 720, section 4.6)")
    p.add_argument("-o", "--output", metavar="FILE", help="write the CSV to FILE instead of stdout")
    p.add_argument("--png", metavar="FILE", help="also draw the map to FILE (PNG)")
    p.set_defaults(run=run)


def run(args):
    if args.where:
        return _run_where(args)
    for name in ("phi", "h", "A", "omega", "chi"):
        if getattr(args, name) is not None:
            flag = "--" + name
            raise ParameterError(flag, getattr(args, name), "only with --where MODEL")
    if len(args.n) > 2:
        raise ParameterError("n", args.n, "one number N, or two N_A N_B")
    n = args.n[0] if len(args.n) == 1 else tuple(args.n)
    m = lock_map(tuple(args.a_range), tuple(args.b_range), n, theta0=args.theta0,
                 window=tuple(args.window))
    if args.output:
        m.to_csv(args.output)
    else:
        sys.stdout.write(m.to_csv())
        sys.stdout.flush()
    if args.png:
        from .._plotting.figures import save_png
        from .._plotting.lockmap import plot_lock_map

        save_png(plot_lock_map(m), args.png)
    return 0


def _run_where(args):
    for name in ("output", "png"):
        if getattr(args, name):
            raise ParameterError("--" + name, getattr(args, name), "only without --where")
    if args.phi is None:
        raise ParameterError("phi", None, "required with --where: " + describe("phi"))
    p = where(args.where, phi=args.phi, h=args.h, A=args.A, omega=args.omega,
              theta0=args.theta0, window=tuple(args.window), chi=args.chi)
    h = "" if p.h is None else f", h = {p.h:g}"
    h += "" if p.chi is None else f", chi = {p.chi:g} deg"
    lines = [
        f"model: {p.model} (phi = {p.phi:g} deg{h}, A = {p.A:.6g} 1/s, omega = {p.omega:.6g} rad/s)",
        f"a = {p.a:.6f}",
        f"b = {p.b:.6f}",
        f"a_c(b) = {p.a_c:.6f}",
        f"rho = {p.rho:.6f} (error < {max(p.rho_err, 1e-12):.1g})",
        p.state,
        f"mean i = {p.mean_i:.4f} deg (rotation {p.window[0]:g}-{p.window[1]:g} deg, "
        f"theta_T0 = {p.theta0:g} deg)",
    ]
    sys.stdout.write("\n".join(lines) + "\n")
    sys.stdout.flush()
    return 0
