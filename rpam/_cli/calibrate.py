"""``rpam calibrate --phi PHI --i I``: the h of the revised model giving an averaged i (section 4.6)."""

from __future__ import annotations

import json
import math
import sys

from .main import fmt_default
from .._solving.solve import DEFAULTS


def add_parser(sub):
    p = sub.add_parser(
        "calibrate",
        help="calibrate h of the revised double-shearing model from (phi, averaged i)",
        description="The h of the revised double-shearing model whose deviation i, averaged over "
        "a window of rotation of the strain-rate axes (default 120-720 deg, theta_T0 = 45 deg), "
        "equals the target, and the interval of h keeping it within +/- tol (section 4.6, Fig 6). "
        "The first two lines are 'h = <value>' and 'interval = [<low>, <high>]'. Angles in degrees.",
    )
    p.add_argument("--phi", type=float, required=True, help="angle of internal friction [deg]")
    p.add_argument("--i", type=float, required=True, dest="i_target",
                   help="target averaged deviation i [deg], < 0 (e.g. -20)")
    p.add_argument("--tol", type=float, default=1.0, help="tolerance on i [deg] (default: 1)")
    p.add_argument("--theta0", type=float, default=45.0,
                   help="initial stress axis angle theta_T^0 [deg] (default: 45)")
    p.add_argument("--A", type=float, dest="A",
                   help=f"RPAM rate amplitude [1/s] (default: {fmt_default(DEFAULTS['A'])})")
    p.add_argument("--omega", type=float,
                   help=f"RPAM axis rotation rate [rad/s] (default: {fmt_default(DEFAULTS['omega'])})")
    p.add_argument("--window", type=float, nargs=2, default=(120.0, 720.0), metavar=("LOW", "HIGH"),
                   help="window of rotation |theta_D - theta_D0| averaged over [deg] (default: 120 720)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead")
    p.set_defaults(run=run)


def _fmt(x):
    return "inf" if math.isinf(x) else f"{x:.6g}"


def run(args):
    from .._analysis.calibrate import calibrate_h

    c = calibrate_h(
        args.phi, args.i_target, args.tol, theta0=args.theta0, A=args.A, omega=args.omega,
        window=tuple(args.window),
    )
    if args.json:
        sys.stdout.write(json.dumps(c.as_dict()) + "\n")
        return 0
    lo, hi = c.interval
    sys.stdout.write(
        f"h = {_fmt(c.h)}\n"
        f"interval = [{_fmt(lo)}, {_fmt(hi)}]\n"
        f"# revised double-shearing, phi = {c.phi:g} deg, averaged i = {c.i_target:g} +/- {c.tol:g} deg "
        f"over {c.window[0]:g}-{c.window[1]:g} deg of rotation, theta_T0 = {c.theta0:g} deg, "
        f"A = {c.A:.6g} 1/s, omega = {c.omega:.6g} rad/s\n"
        f"# i at h: {c.i_at_h:.6f} deg; "
        + ("locked over the whole h range searched\n" if math.isnan(c.h_lock) else
           f"locked (over the window) for h >= {_fmt(c.h_lock)}, averaged i there {c.i_lock:.4g} deg\n")
    )
    return 0
