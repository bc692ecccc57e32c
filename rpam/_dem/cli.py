"""``rpam dem FLOW ...``: run an rpam flow on a DEM assembly with YADE, write rpam's measured CSV.

Registered in the ``rpam`` command by ``add_parser(subparsers)`` (it sets ``run``, as every
subcommand of rpam does); meanwhile ``python -m rpam._dem ARGS`` runs :func:`main`.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import fields

import rpam

from .run import DEFAULTS, QUASI_STATIC_I, DemOptions, YadeMissing, run_dem

EXIT_USAGE = 2
_HELP = {
    "particles": "number of spheres",
    "radius_mm": "mean radius [mm]",
    "radius_spread": "radii uniform in r (1 +- spread) [-]",
    "friction_deg": "contact friction angle during the flow [deg]",
    "packing": "dense (compressed frictionless) or loose (compressed with the contact friction)",
    "young_mpa": "contact modulus E [MPa] (kn = 2 E r1 r2/(r1 + r2), YADE's FrictPhys)",
    "stiffness_ratio": "ks/kn [-]",
    "density_kg_m3": "particle density [kg/m3] (default: scaled to give --inertial-number)",
    "inertial_number": "target inertial number I = gamma_dot d sqrt(rho/p0) of the density scaling",
    "damping": "NewtonIntegrator's local damping [-]",
    "p0_kpa": "mean stress of the isotropic compression, held during the flow [kPa]",
    "hold": "what the servo on L33 holds at p0: p (the mean stress) or sigma33",
    "seed": "random seed of the cloud of spheres",
    "dt_safety": "time step as a fraction of YADE's PWaveTimeStep",
    "servo_gain": "servo on L33: L33 = -gain x rate scale x (p0 - p)/p0",
    "servo_max_strain_per_step": "largest strain increment per step of the servos",
    "relax_steps": "steps of relaxation after the compression",
    "max_prep_steps": "largest number of steps of the compression (and of the relaxation)",
}


def add_arguments(p):
    p.add_argument("flow", choices=list(rpam.FLOWS), metavar="FLOW", help="one of: " + ", ".join(rpam.FLOWS))
    p.add_argument("--A", type=float, dest="A", help="RPAM rate amplitude [1/s]")
    p.add_argument("--omega", type=float, help="RPAM angular rate [rad/s]")
    p.add_argument("--gamma-dot", type=float, dest="gamma_dot", help="shear rate [1/s]")
    p.add_argument("--rate", type=float, help="pure-shear stretching rate [1/s]")
    p.add_argument("--angle", type=float, help="pure-shear axis [deg]")
    p.add_argument("--gamma-amplitude", type=float, dest="gamma_amplitude", help="cyclic shear amplitude [-]")
    p.add_argument("--shape", choices=["triangle", "sine"], help="cyclic wave form")
    p.add_argument("--flow-file", dest="flow_file", help="a table of L(t) (flow table)")
    p.add_argument("--t-end", type=float, dest="t_end", default=20.0, help="duration [s] (default: 20)")
    p.add_argument("--n-points", type=int, dest="n_points", default=201,
                   help="recorded times, evenly spaced over [0, t_end] (default: 201)")
    for f in fields(DemOptions):
        typ = {"int": int, "float": float, "str": str}.get(str(f.type).split(" ")[0], float)
        if f.name == "density_kg_m3":
            typ = float
        kw = {"choices": ["dense", "loose"]} if f.name == "packing" else (
            {"choices": ["p", "sigma33"]} if f.name == "hold" else {})
        names = ["--" + f.name.replace("_", "-")] + {"p0_kpa": ["--p0"], "friction_deg": ["--friction"]}.get(f.name, [])
        p.add_argument(*names, dest=f.name, type=typ, default=f.default,
                       help=f"{_HELP[f.name]} (default: {f.default})", **kw)
    p.add_argument("--out", required=True, metavar="FILE", help="the measured CSV to write")
    p.add_argument("--keep-raw", metavar="FILE", help="also keep YADE's raw record")
    p.add_argument("--quiet", action="store_true", help="no progress line")


def add_parser(sub):
    """Register ``rpam dem`` in the ``rpam`` command's subparsers."""
    p = sub.add_parser("dem", help="run a flow on a DEM assembly with YADE, write a measured CSV",
                       description="Run an rpam flow on a periodic DEM cell of frictional spheres with "
                       "YADE (apt-get install yade) and write rpam's measured CSV (theta_T of the "
                       "assembly's stress, theta_D, i, p, q/p, eps_v, fabric, Z, I) with the loading "
                       "in its metadata, so that `rpam fit FILE --compare` ranks the models.")
    add_arguments(p)
    p.set_defaults(run=run)
    return p


def _progress_printer(stream):
    last = [0.0]

    def show(phase, frac, step, elapsed):
        now = time.time()
        if now - last[0] < 0.5 and frac < 1.0:
            return
        last[0] = now
        stream.write(f"\rrpam dem: {phase:<8} {100 * frac:5.1f} %  step {step:>9}  {elapsed:7.1f} s")
        stream.flush()
    return show


def run(args):
    opts = DemOptions(**{f.name: getattr(args, f.name) for f in fields(DemOptions)})
    flow_kw = {k: getattr(args, k) for k in ("A", "omega", "gamma_dot", "rate", "angle", "gamma_amplitude",
                                             "shape", "flow_file") if getattr(args, k) is not None}
    err = sys.stderr
    try:
        text = run_dem(args.flow, t_end=args.t_end, n_points=args.n_points, options=opts, out=args.out,
                       keep_raw=args.keep_raw, progress=None if args.quiet else _progress_printer(err),
                       **flow_kw)
    except YadeMissing as exc:
        print(f"rpam: error: {exc}", file=err)
        return EXIT_USAGE
    except RuntimeError as exc:
        if not args.quiet:
            err.write("\n")
        print(f"rpam: error: {exc}", file=err)
        return 1
    if not args.quiet:
        err.write("\n")
    from .post import quasi_static_warning

    w = quasi_static_warning(text, QUASI_STATIC_I)
    if w:
        print("rpam: " + w, file=err)
    meta = dict(line[2:].split(": ", 1) for line in text.splitlines() if line.startswith("# ") and ": " in line)
    print(f"rpam dem: wrote {args.out}: {meta.get('dem_particles')} particles, "
          f"{meta.get('dem_flow_steps')} steps in {float(meta.get('dem_wall_flow_s', 'nan')):.1f} s "
          f"({float(meta.get('dem_particle_steps_per_s', 'nan')):.3g} particle-steps/s), "
          f"mean I = {meta.get('dem_inertial_number_mean')}, phi_m = {meta.get('phi_deg')} deg", file=err)
    return 0


def main(argv=None):
    """``python -m rpam._dem ARGS`` (the same as ``rpam dem ARGS``)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    p = argparse.ArgumentParser(prog="rpam dem")
    add_arguments(p)
    args = p.parse_args(argv)
    try:
        return run(args)
    except rpam.ParameterError as exc:
        print(f"rpam: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
