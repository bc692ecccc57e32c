"""``rpam solve MODEL ...``: one solution as CSV."""

from __future__ import annotations

import sys

from .main import fmt_default
from .._solving.flows import _FLOW_KEYWORDS, FLOWS, SHAPES
from .._solving.integrate import METHODS
from .._solving.models import MODELS
from .._solving.solve import DEFAULTS, solve


def add_parser(sub):
    p = sub.add_parser(
        "solve",
        help="solve one model and write CSV",
        description="Solve one model under one flow and write the CSV (metadata lines "
        "starting with '#', then t_s,theta_D_deg,theta_E_deg,E_alpha,E_beta,theta_T_deg,i_deg). "
        "Angles in degrees.",
    )
    p.add_argument("model", choices=list(MODELS), metavar="MODEL", help="one of: " + ", ".join(MODELS))
    p.add_argument("--phi", type=float, help="angle of internal friction [deg], 1e-6 <= phi <= 90 "
                   "(required except for coaxial)")
    p.add_argument("--h", type=float, help="revised double-shearing parameter [-], h >= 0 "
                   "(-1 gives back double-shearing)")
    p.add_argument("--chi", type=float, help="angle of dilatancy [deg], 0 <= chi < phi, for double-shearing, "
                   "revised-double-shearing and cosserat: adds the volumetric rate D_v_per_s and strain "
                   "eps_v (eq 17a; dilation positive) to the CSV (default: none, incompressible)")
    p.add_argument("--theta0", type=float, default=45.0,
                   help="initial stress axis angle theta_T^0 [deg] (default: 45)")
    add_flow_arguments(p)
    p.add_argument("--t-end", type=float, dest="t_end", default=20.0, help="duration [s] (default: 20)")
    p.add_argument("--n-points", type=int, dest="n_points",
                   help="number of samples (default: 2001; with euler the densest grid "
                   "of at most 2001 samples on the steps)")
    p.add_argument("--method", choices=list(METHODS), default="adaptive",
                   help="adaptive (compiled Dormand-Prince 5(4), rtol=atol=1e-12) or euler (the paper's eq 32) "
                   "(default: adaptive)")
    p.add_argument("--dt", type=float, help="Euler step [s] (required with --method euler; paper: 2e-5)")
    p.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of stdout")
    p.set_defaults(run=run)



def flow_arguments(args):
    """The flow keywords of :func:`rpam.solve` from the flags of :func:`add_flow_arguments`."""
    return {"flow": args.flow, **{k: getattr(args, k) for k in _FLOW_KEYWORDS}}


def add_flow_arguments(p, *, flow_default="rpam", flow_help="flow (default: rpam)"):
    """The flow flags of ``rpam solve`` (``--flow`` and each flow's parameters), shared by
    the commands that solve a flow (``rpam fit``; ``rpam animate`` takes solve's actions)."""
    p.add_argument("--flow", choices=list(FLOWS), default=flow_default,
                   help=flow_help + ": rpam (--A, --omega), simple-shear (--gamma-dot), "
                   "pure-shear (--rate, --angle), cyclic-simple-shear (--gamma-amplitude, --gamma-dot, "
                   "--shape), table (--flow-file)")
    p.add_argument("--A", type=float, dest="A",
                   help=f"RPAM rate amplitude [1/s] (default: {fmt_default(DEFAULTS['A'])})")
    p.add_argument("--omega", type=float,
                   help=f"RPAM axis rotation rate [rad/s] (default: {fmt_default(DEFAULTS['omega'])})")
    p.add_argument("--gamma-dot", type=float, dest="gamma_dot",
                   help="simple-shear rate [1/s] (required with --flow simple-shear), or the peak rate "
                   "of cyclic-simple-shear, > 0 (required there)")
    p.add_argument("--rate", type=float,
                   help="pure-shear principal stretching rate [1/s], > 0 (required with --flow pure-shear)")
    p.add_argument("--angle", type=float,
                   help="pure-shear angle of the major stretching axis to X [deg] (default: 0)")
    p.add_argument("--gamma-amplitude", type=float, dest="gamma_amplitude",
                   help="cyclic-simple-shear strain amplitude [-], gamma cycles between -a and +a "
                   "(required with --flow cyclic-simple-shear)")
    p.add_argument("--shape", choices=list(SHAPES),
                   help="cyclic-simple-shear wave form: triangle (|dgamma/dt| = gamma_dot) or sine "
                   "(default: triangle)")
    p.add_argument("--flow-file", dest="flow_file", metavar="FILE",
                   help="table flow: CSV of L(t) with the header t_s,L11_per_s,L12_per_s,L21_per_s,L22_per_s "
                   "[s, 1/s], piecewise linear between rows (required with --flow table)")


def run(args):
    explicit = MODELS[args.model].kind != "rate"
    r = solve(
        args.model,
        phi=args.phi,
        h=args.h,
        theta0=args.theta0,
        t_end=args.t_end,
        n_points=args.n_points,
        method="adaptive" if explicit and args.method == "adaptive" else args.method,
        dt=args.dt,
        chi=args.chi,
        **flow_arguments(args),
    )
    text = r.to_csv()
    if args.output:
        from .._solving.result import write_text_atomic

        write_text_atomic(args.output, text)
    else:
        sys.stdout.write(text)
        sys.stdout.flush()
    if not r.euler_stable:  # the numbers written are not a solution: one warning line
        print(f"rpam: warning: {r.message}", file=sys.stderr)
    elif not r.success:  # masked samples where the model has no real solution
        print(f"rpam: note: {r.message}", file=sys.stderr)
    return 0
