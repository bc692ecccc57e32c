"""The YADE side of ``rpam dem``: run inside YADE (``yade -n -x yade_driver.py JOB.json``).

This script runs in YADE's own Python (Debian's yade links its own Python 3.11 and numpy):
it must not import rpam (rpam needs numba, which YADE's Python does not have). It reads the
job written by ``rpam._dem.run``, builds a periodic cell of frictional spheres, compresses it
isotropically to the mean stress p0 with a servo on the cell's strain rate, relaxes it, then
imposes the flow's in-plane velocity gradient L(t) on the cell at every step (evaluated at
the middle of the step, from the flow's closed form or its table) while a servo on the
out-of-plane strain rate L33 holds the mean stress p (or sigma33) at p0. At the job's record
times it writes the raw quantities to the raw CSV (``# key: value`` metadata, then rows):

- ``t_s``: the time of the record [s] (shear time, 0 at the start of the flow);
- ``tL_s``: the time at which the velocity gradient of that step was evaluated (t + dt/2);
- ``L11 .. L33``: the velocity gradient YADE applied in that step (``O.cell.velGrad``, read
  back after NewtonIntegrator), L_ij = dv_i/dx_j [1/s];
- ``S11 .. S33``: the Love-Weber stress ``utils.getStress()`` [Pa], YADE's convention:
  **tension positive** (compression negative), as the paper's;
- ``F11 .. F33``: the cell's deformation since the start of the flow, trsf . trsf0^-1 [-];
- ``Fab11 .. Fab33``: the fabric tensor (1/Nc) sum n n of the contact normals;
- ``Z``, ``Zm``: coordination number (all interactions; without rattlers), ``unbalanced``,
  ``I`` the inertial number 2 D_I d sqrt(rho / p) with the applied L and the current p.

Progress lines ``DEMPROGRESS phase fraction step elapsed_s`` go to stdout.
"""

import json
import math
import sys
import time

import numpy as np
from yade import pack, utils  # noqa: F401  (the yade names below come from YADE's builtins)

try:
    import yade as _yade
    YADE_VERSION = str(_yade.config.version)
except Exception:  # pragma: no cover - depends on the YADE build
    YADE_VERSION = "unknown"


def flow_rates(flow, t):
    """D11, D22, D12, W12 [1/s] of the flow at time t: the same formulas, in the same order of
    operations, as rpam's flows (so that rpam's ``rates(t)`` gives the same floats)."""
    name = flow["flow"]
    if name == "rpam":
        A, w = flow["A"], flow["omega"]
        s = math.sin(2.0 * w * t)
        c = math.cos(2.0 * w * t)
        return A * s, -A * s, A * c, A * c
    if name == "simple-shear":
        half = 0.5 * flow["gamma_dot"] * 1.0
        return 0.0, 0.0, half, half
    if name == "pure-shear":
        a2 = 2.0 * math.radians(flow["angle"])
        c, s = flow["rate"] * math.cos(a2), flow["rate"] * math.sin(a2)
        return c, -c, s, 0.0
    if name == "cyclic-simple-shear":
        gd, ga = flow["gamma_dot"], flow["gamma_amplitude"]
        phase = t * (gd / ga)
        if flow.get("shape", "triangle") == "sine":
            g = gd * math.cos(phase)
        else:
            unit = ga / gd
            k = max(math.floor((phase + 1.0) / 2.0), 0.0)
            if t >= (2.0 * k + 1.0) * unit:
                k += 1.0
            if k > 0 and t < (2.0 * k - 1.0) * unit:
                k -= 1.0
            g = gd * (1.0 if k % 2 == 0 else -1.0)
        half = 0.5 * g
        return 0.0, 0.0, half, half
    if name == "table":
        tt = flow["_t"]
        return tuple(float(np.interp(t, tt, flow["_R"][c])) for c in range(4))
    raise ValueError(f"flow {name!r} is not known to the YADE driver")


def main(job_path):
    with open(job_path) as fh:
        job = json.load(fh)
    flow = dict(job["flow"])
    if flow["flow"] == "table":
        flow["_t"] = np.asarray(flow["table_t"], dtype=float)
        flow["_R"] = np.asarray(flow["table_R"], dtype=float)
    o = job["options"]
    wall0 = time.time()
    p0 = float(o["p0_kpa"]) * 1e3
    n = int(o["particles"])
    r_mean = float(o["radius_mm"]) * 1e-3
    fuzz = float(o["radius_spread"])
    rho = float(job["density"])
    mu = math.radians(float(o["friction_deg"]))
    mu_prep = math.radians(float(job["prep_friction_deg"]))
    hold = o["hold"]

    O.periodic = True
    # a gas of spheres at a solid fraction of about 0.2 in a cubic cell
    vol = n * 4.0 / 3.0 * math.pi * r_mean ** 3 * (1.0 + fuzz ** 2) / 0.2
    side = vol ** (1.0 / 3.0)
    sp = pack.SpherePack()
    got = sp.makeCloud((0, 0, 0), (side, side, side), rMean=r_mean, rRelFuzz=fuzz, num=n,
                       periodic=True, seed=int(o["seed"]))
    if got != n:
        raise SystemExit(f"DEMERROR makeCloud placed {got} of {n} spheres")
    O.cell.hSize = Matrix3(side, 0, 0, 0, side, 0, 0, 0, side)
    mat = O.materials.append(FrictMat(young=float(o["young_mpa"]) * 1e6, poisson=float(o["stiffness_ratio"]),
                                      frictionAngle=mu_prep, density=rho))
    sp.toSimulation(material=mat)
    d_mean = 2.0 * r_mean

    state = {"L33": 0.0, "phase": "compress", "t0": None, "rec": [], "p": 0.0, "F0inv": None,
             "iso_rate": 0.0}
    # the largest strain increment per step of the servos (a fraction of the gas-phase rate)
    max_inc = float(o["servo_max_strain_per_step"])
    gain = float(o["servo_gain"])

    def mean_p(S):
        return -(S[0, 0] + S[1, 1] + S[2, 2]) / 3.0

    def compress():
        S = utils.getStress()
        p = mean_p(S)
        state["p"] = p
        err = max(-1.0, min(1.0, (p0 - p) / p0))
        e = -max_inc * err / O.dt
        O.cell.velGrad = Matrix3(e, 0, 0, 0, e, 0, 0, 0, e)

    def shear():
        t = O.time - state["t0"]
        tL = t + 0.5 * O.dt
        D11, D22, D12, W12 = flow_rates(flow, tL)
        if O.iter % 5 == 0 or state.get("S") is None:
            state["S"] = utils.getStress()
        S = state["S"]
        target = -S[2, 2] if hold == "sigma33" else mean_p(S)
        err = max(-1.0, min(1.0, (p0 - target) / p0))
        L33 = -gain * rate_scale * err
        lim = max_inc / O.dt
        L33 = max(-lim, min(lim, L33))
        state["L33"] = L33
        state["tL"] = tL
        O.cell.velGrad = Matrix3(D11, D12 + W12, 0, D12 - W12, D22, 0, 0, 0, L33)

    rate_scale = float(job["rate_scale"])
    O.engines = [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb()]),
        InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                        [Law2_ScGeom_FrictPhys_CundallStrack()]),
        PyRunner(command="compress()", iterPeriod=1, label="control"),
        NewtonIntegrator(damping=float(o["damping"])),
    ]
    g = globals()
    g["compress"], g["shear"] = compress, shear
    O.dt = float(o["dt_safety"]) * utils.PWaveTimeStep()

    def progress(phase, frac):
        print(f"DEMPROGRESS {phase} {frac:.4f} {O.iter} {time.time() - wall0:.1f}", flush=True)

    # --- isotropic compression to p0, then relaxation with the final friction ------------
    max_prep = int(o["max_prep_steps"])
    chunk = 2000
    steps_prep = 0
    while True:
        O.run(chunk, True)
        steps_prep += chunk
        p = state["p"]
        progress("compress", min(1.0, p / p0))
        if abs(p - p0) < 0.01 * p0 and utils.unbalancedForce() < 0.02:
            break
        if steps_prep >= max_prep:
            raise SystemExit(f"DEMERROR the isotropic compression did not reach p0 = {p0:g} Pa in "
                             f"{max_prep} steps (p = {p:g} Pa); raise --max-prep-steps")
    # the final friction on the material and on every existing contact
    O.materials[mat].frictionAngle = mu
    for i in O.interactions:
        if i.isReal:
            i.phys.tangensOfFrictionAngle = math.tan(mu)
    relax = 0
    while True:
        O.run(chunk, True)
        relax += chunk
        p = state["p"]
        progress("relax", min(1.0, relax / float(o["relax_steps"])))
        if relax >= int(o["relax_steps"]) and abs(p - p0) < 0.01 * p0 and utils.unbalancedForce() < 0.01:
            break
        if relax >= max_prep:
            raise SystemExit("DEMERROR the relaxation did not settle (unbalanced force "
                             f"{utils.unbalancedForce():.3g}); raise --max-prep-steps")
    wall_prep = time.time() - wall0
    prep = {"solid_fraction_p0": sum(b.shape.radius ** 3 for b in O.bodies) * 4.0 / 3.0 * math.pi / O.cell.volume,
            "Z_p0": utils.avgNumInteractions(), "prep_steps": steps_prep + relax}

    # --- the flow ---------------------------------------------------------------------------
    state["t0"] = O.time
    trsf0 = Matrix3(O.cell.trsf)
    state["F0inv"] = trsf0.inverse()
    V0 = O.cell.volume
    t_rec = [float(x) for x in job["t_record"]]
    t_end = t_rec[-1]
    O.engines[3].command = "shear()"
    rows = []
    wall_shear0 = time.time()
    iter0 = O.iter

    def record():
        t = O.time - state["t0"]
        S = utils.getStress()
        Lm = O.cell.velGrad
        F = O.cell.trsf * state["F0inv"]
        fab = utils.fabricTensor()[0]
        p = mean_p(S)
        D11, D22, D12 = Lm[0, 0], Lm[1, 1], 0.5 * (Lm[0, 1] + Lm[1, 0])
        DI = math.sqrt((0.5 * (D11 - D22)) ** 2 + D12 ** 2)
        I = 2.0 * DI * d_mean * math.sqrt(rho / p) if p > 0 else float("inf")
        row = [t, state["tL"]]
        row += [float(Lm[a, b]) for a in range(3) for b in range(3)]
        row += [float(S[a, b]) for a in range(3) for b in range(3)]
        row += [float(F[a, b]) for a in range(3) for b in range(3)]
        row += [float(fab[a, b]) for a in range(3) for b in range(3)]
        row += [utils.avgNumInteractions(), utils.avgNumInteractions(skipFree=True),
                utils.unbalancedForce(), I, float(O.cell.volume) / V0, O.iter - iter0]
        rows.append(row)

    next_k = 0
    n_steps_est = int(math.ceil(t_end / O.dt)) + 1
    last_print = time.time()
    while next_k < len(t_rec):
        t = O.time - state["t0"]
        # run to the first step whose start time reaches the next record time
        k_steps = max(0, int(math.ceil((t_rec[next_k] - t) / O.dt - 1e-9)))
        if k_steps:
            O.run(k_steps, True)
        # the control of the next step has not run yet: evaluate its velGrad, then record
        # after one step (the stress at the start of that step, its applied velGrad)
        O.engines = O.engines + [PyRunner(command="record()", iterPeriod=1, label="rec")]
        g["record"] = record
        O.run(1, True)
        O.engines = O.engines[:-1]
        next_k += 1
        if time.time() - last_print > 2.0 or next_k == len(t_rec):
            progress("flow", next_k / len(t_rec))
            last_print = time.time()
    wall_shear = time.time() - wall_shear0
    steps = O.iter - iter0
    meta = {
        "yade_version": YADE_VERSION,
        "particles": n, "density_kg_m3": rho, "d_mean_m": d_mean, "dt_s": float(O.dt),
        "prep_steps": prep["prep_steps"], "solid_fraction_p0": prep["solid_fraction_p0"],
        "Z_p0": prep["Z_p0"], "flow_steps": steps, "wall_prep_s": wall_prep,
        "wall_flow_s": wall_shear, "wall_s": time.time() - wall0,
        "particle_steps_per_s": n * steps / wall_shear if wall_shear > 0 else float("nan"),
        "steps_estimated": n_steps_est,
    }
    cols = (["t_s", "tL_s"] + [f"L{a}{b}" for a in (1, 2, 3) for b in (1, 2, 3)]
            + [f"S{a}{b}" for a in (1, 2, 3) for b in (1, 2, 3)]
            + [f"F{a}{b}" for a in (1, 2, 3) for b in (1, 2, 3)]
            + [f"Fab{a}{b}" for a in (1, 2, 3) for b in (1, 2, 3)]
            + ["Z", "Zm", "unbalanced", "I", "V_over_V0", "step"])
    with open(job["raw_path"] + ".part", "w") as fh:
        for k, v in meta.items():
            fh.write(f"# {k}: {v}\n")
        fh.write(",".join(cols) + "\n")
        for row in rows:
            fh.write(",".join(repr(float(x)) for x in row) + "\n")
    import os
    os.replace(job["raw_path"] + ".part", job["raw_path"])
    print(f"DEMDONE {job['raw_path']}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1])
    sys.exit(0)
