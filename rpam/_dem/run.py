"""Build a DEM job from an rpam flow, run YADE on it, and post-process its raw record.

The flow's L(t) is evaluated by YADE from the flow's closed form (its parameters are passed
in the job; a table flow passes its rows), in the same floating-point operations as rpam's
``rates(t)``; :func:`rpam._dem.post.check_velgrad` then proves that the velocity gradient
YADE applied equals rpam's at every recorded time.
"""

from __future__ import annotations

import json
import math
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, fields

import numpy as np

import rpam

__all__ = ["run_dem", "DemOptions", "YadeMissing"]

#: The YADE-side script (runs in YADE's Python, imports numpy only).
DRIVER = os.path.join(os.path.dirname(os.path.abspath(__file__)), "yade_driver.py")
#: Inertial number above which a run is not quasi-static (a warning names it and the fix).
QUASI_STATIC_I = 1e-3


class YadeMissing(RuntimeError):
    """YADE is not installed (the message names ``apt-get install yade``)."""


@dataclass(frozen=True)
class DemOptions:
    """The assembly and the run. Units are in the names; the defaults are those below.

    Parameters
    ----------
    particles : int
        Number of spheres in the periodic cell.
    radius_mm : float
        Mean radius of the spheres [mm].
    radius_spread : float
        Relative half-width of the uniform radius distribution [-] (YADE's makeCloud
        ``rRelFuzz``: radii in r (1 ± spread)).
    friction_deg : float
        Contact (interparticle) friction angle during the flow [deg].
    packing : {"dense", "loose"}
        "dense": compressed frictionless, then given ``friction_deg``; "loose": compressed
        with ``friction_deg``.
    young_mpa : float
        Contact modulus E [MPa] (YADE's Ip2_FrictMat_FrictMat_FrictPhys:
        kn = 2 E r1 r2 / (r1 + r2)).
    stiffness_ratio : float
        ks / kn [-].
    density_kg_m3 : float or None
        Particle density [kg/m³]; None: scaled so that the flow's largest shear rate gives
        the inertial number ``inertial_number`` at p0 (density scaling).
    inertial_number : float
        The target I = γ̇ d sqrt(ρ / p) of the density scaling [-].
    damping : float
        NewtonIntegrator's local (Cundall) damping [-].
    p0_kpa : float
        Mean stress of the isotropic compression, held during the flow [kPa].
    hold : {"p", "sigma33"}
        What the servo on L33 holds at p0: the mean stress (σ11 + σ22 + σ33)/3, or σ33.
    seed : int
        Random seed of the cloud of spheres.
    dt_safety, servo_gain, servo_max_strain_per_step, relax_steps, max_prep_steps
        The time step's fraction of YADE's critical step [-], the servo's gain [-] and its
        largest strain per step [-], the relaxation's steps and the compression's step limit.
    """

    particles: int = 300
    radius_mm: float = 0.5
    radius_spread: float = 0.3
    friction_deg: float = 30.0
    packing: str = "dense"
    young_mpa: float = 100.0
    stiffness_ratio: float = 0.5
    density_kg_m3: float | None = None
    inertial_number: float = 5e-4
    damping: float = 0.2
    p0_kpa: float = 100.0
    hold: str = "p"
    seed: int = 1
    dt_safety: float = 0.5
    servo_gain: float = 20.0
    servo_max_strain_per_step: float = 2e-5
    relax_steps: int = 5000
    max_prep_steps: int = 400_000

    def check(self):
        P = rpam.ParameterError
        lim = {"particles": (10, 100_000), "radius_mm": (1e-3, 1e3), "radius_spread": (0.0, 0.9),
               "friction_deg": (0.0, 89.0), "young_mpa": (1e-3, 1e6), "stiffness_ratio": (0.0, 1.0),
               "inertial_number": (1e-7, 1.0), "damping": (0.0, 0.99), "p0_kpa": (1e-3, 1e6),
               "seed": (0, 2**31 - 1), "dt_safety": (0.01, 0.9), "servo_gain": (0.0, 1e4),
               "servo_max_strain_per_step": (1e-9, 1e-2), "relax_steps": (0, 10**8),
               "max_prep_steps": (1000, 10**9)}
        for name, (lo, hi) in lim.items():
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= hi):
                raise P(name, v, f"{lo:g} <= {name} <= {hi:g}")
        if self.density_kg_m3 is not None and not (0 < self.density_kg_m3 <= 1e12):
            raise P("density_kg_m3", self.density_kg_m3, "0 < density <= 1e12 [kg/m3]")
        if self.packing not in ("dense", "loose"):
            raise P("packing", self.packing, "dense or loose")
        if self.hold not in ("p", "sigma33"):
            raise P("hold", self.hold, "p or sigma33")
        return self


DEFAULTS = DemOptions()


def find_yade():
    """The path of the ``yade`` command, or :class:`YadeMissing` naming how to install it."""
    exe = os.environ.get("RPAM_YADE") or shutil.which("yade")
    if not exe:
        raise YadeMissing("rpam dem needs YADE, which is not installed: apt-get install yade "
                          "(Debian/Ubuntu; or set RPAM_YADE to the yade command)")
    return exe


def build_flow(flow="rpam", *, t_end=20.0, n_points=201, **kw):
    """The rpam flow object of ``flow`` and its keyword arguments, validated as
    :func:`rpam.solve` validates them (a one-line ParameterError otherwise), and its
    keyword arguments as rpam records them."""
    r = rpam.solve("coaxial", flow=flow, t_end=t_end, n_points=n_points, **kw)
    pp = r.params
    name = r.flow
    if name == "rpam":
        fl = rpam.RPAMFlow(A=float(pp["A"]), omega=float(pp["omega"]))
    elif name == "simple-shear":
        fl = rpam.SimpleShearFlow(gamma_dot=float(pp["gamma_dot"]))
    elif name == "pure-shear":
        fl = rpam.PureShearFlow(rate=float(pp["rate"]), angle=float(pp["angle"]))
    elif name == "cyclic-simple-shear":
        fl = rpam.CyclicSimpleShearFlow(gamma_dot=float(pp["gamma_dot"]),
                                        gamma_amplitude=float(pp["gamma_amplitude"]),
                                        shape=pp.get("shape") or "triangle")
    elif name == "table":
        fl = rpam.read_table(pp["flow_file"])
    else:  # pragma: no cover - rpam.solve accepts only these names
        raise rpam.ParameterError("flow", flow, "a flow name of rpam: " + ", ".join(rpam.FLOWS))
    return fl


def flow_job(fl):
    """The flow as the YADE driver reads it (its name and closed-form parameters)."""
    kw = {k: v for k, v in fl.solve_kwargs().items()}
    if fl.name == "table":
        L = np.asarray(fl.L, dtype=float)
        R = np.stack([L[:, 0], L[:, 3], 0.5 * (L[:, 1] + L[:, 2]), 0.5 * (L[:, 1] - L[:, 2])])
        kw.update(table_t=[float(x) for x in fl.t], table_R=R.tolist(), flow_file=str(fl.path),
                  flow_file_sha256=fl.sha256)
    return kw


def density_for(fl, opts):
    """The particle density [kg/m3]: the given one, or the density scaling that gives the
    target inertial number at the flow's largest shear rate (gamma_dot = the strain-rate
    circle's diameter, sqrt(D_alpha^2 + D_beta^2))."""
    if opts.density_kg_m3 is not None:
        return float(opts.density_kg_m3)
    gdot = float(fl.deviator_radius_max())
    d = 2.0 * opts.radius_mm * 1e-3
    return opts.p0_kpa * 1e3 * (opts.inertial_number / (gdot * d)) ** 2


def predicted_inertial_number(fl, opts, density):
    gdot = float(fl.deviator_radius_max())
    return gdot * 2.0 * opts.radius_mm * 1e-3 * math.sqrt(density / (opts.p0_kpa * 1e3))


def command_line(flow_kwargs, t_end, n_points, opts, out):
    """The ``rpam dem`` command that reproduces a run (recorded in its CSV)."""
    parts = ["rpam", "dem", flow_kwargs["flow"]]
    flags = {"A": "--A", "omega": "--omega", "gamma_dot": "--gamma-dot", "rate": "--rate",
             "angle": "--angle", "gamma_amplitude": "--gamma-amplitude", "shape": "--shape",
             "flow_file": "--flow-file"}
    for k, f in flags.items():
        if flow_kwargs.get(k) is not None:
            parts += [f, str(flow_kwargs[k])]
    parts += ["--t-end", repr(float(t_end)), "--n-points", str(int(n_points))]
    for f in fields(DemOptions):
        v = getattr(opts, f.name)
        if v != f.default:
            parts += ["--" + f.name.replace("_", "-"), str(v)]
    parts += ["--out", out]
    return " ".join(shlex.quote(p) for p in parts)


def run_dem(flow="rpam", *, t_end=20.0, n_points=201, options: DemOptions = DEFAULTS, out=None,
            progress=None, keep_raw=None, command=None, **flow_kw):
    """Run a flow of rpam on a DEM assembly with YADE and return the measured CSV's text.

    Parameters
    ----------
    flow, **flow_kw
        The flow as in :func:`rpam.solve` (``A`` [1/s], ``omega`` [rad/s], ``gamma_dot`` ...).
    t_end, n_points
        Duration [s] and the number of recorded times (evenly spaced from 0 to t_end).
    options : DemOptions
    out : path, optional
        Where to write the CSV (through a temporary name).
    progress : callable, optional
        progress(phase, fraction, step, elapsed_s) for each progress line of YADE.
    keep_raw : path, optional
        Also keep YADE's raw record there.

    Raises
    ------
    YadeMissing, rpam.ParameterError, RuntimeError (YADE failed: its last lines).
    """
    from . import post

    opts = options.check()
    fl = build_flow(flow, t_end=t_end, n_points=n_points, **flow_kw)
    exe = find_yade()
    rho = density_for(fl, opts)
    t_record = np.linspace(0.0, float(t_end), int(n_points))
    job = {"flow": flow_job(fl), "options": asdict(opts), "density": rho,
           "prep_friction_deg": 0.0 if opts.packing == "dense" else opts.friction_deg,
           "rate_scale": float(fl.rate_scale()), "t_record": t_record.tolist()}
    with tempfile.TemporaryDirectory(prefix="rpam-dem-") as tmp:
        job["raw_path"] = os.path.join(tmp, "raw.csv")
        job_path = os.path.join(tmp, "job.json")
        with open(job_path, "w") as fh:
            json.dump(job, fh)
        wall0 = time.time()
        env = dict(os.environ, OMP_NUM_THREADS="1")
        proc = subprocess.Popen([exe, "-n", "-j", "1", "-x", DRIVER, job_path], stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, cwd=tmp, env=env,
                                stdin=subprocess.DEVNULL)
        tail = []
        for line in proc.stdout:
            line = line.rstrip("\n")
            if line.startswith("DEMPROGRESS"):
                _, phase, frac, step, el = line.split()
                if progress:
                    progress(phase, float(frac), int(step), float(el))
            else:
                tail = (tail + [line])[-20:]
        rc = proc.wait()
        wall = time.time() - wall0
        if rc != 0 or not os.path.exists(job["raw_path"]):
            err = [ln for ln in tail if "DEMERROR" in ln]
            raise RuntimeError("YADE failed (exit %d): %s" % (rc, err[-1].split("DEMERROR", 1)[1].strip()
                               if err else " | ".join(tail[-5:])))
        with open(job["raw_path"]) as fh:
            raw_text = fh.read()
        if keep_raw:
            shutil.copyfile(job["raw_path"], keep_raw)
    if command is None:
        command = command_line(fl.solve_kwargs(), t_end, n_points, opts, os.fspath(out) if out else "run.csv")
    text = post.postprocess(raw_text, fl, options=opts, t_end=t_end, n_points=n_points,
                            command=command, wall_total_s=wall)
    if out:
        post.write_atomic(out, text)
    return text
