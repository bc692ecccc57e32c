"""YADE's raw record of a DEM run -> rpam's measured-data CSV (numpy only).

Sign conventions. YADE's stress (``utils.getStress``) is tension positive, as the paper's
(after Spencer). rpam's theta_T is the axis of the algebraically greatest in-plane principal
stress, the least compressive one (docs/element.md): theta_T = atan2(2 S12, S11 - S22) / 2
with S tension positive (the symmetric part of YADE's Love-Weber stress). The CSV's stress columns ``S11_kpa`` ... keep YADE's sign (tension
positive); ``p_kpa`` is the mean stress, compression positive. ``sin_phi_m`` is the
in-plane mobilised friction, the radius of the in-plane stress circle over its centre.
``fabric_deg`` is the in-plane direction of most contact normals (the major eigenvector of
the fabric tensor), which under a deviator lies near the major compression, theta_T + 90.
``eps_v`` = ln(V / V0), extension (dilation) positive as rpam's strain.
"""

from __future__ import annotations

import io
import math
import os
import tempfile

import numpy as np

import rpam

#: The velocity gradient YADE applied must equal the flow's to this (relative) at every record.
VELGRAD_RTOL = 1e-12
#: Rows whose in-plane deviator is below this fraction of the run's median are dropped from
#: the CSV: there the stress is (nearly) isotropic and theta_T is not defined (the first
#: records, before the assembly has mobilised any friction).
ISOTROPIC_FRACTION = 0.2

#: The rpam metadata keys of the flows' parameters (as ``rpam solve`` writes them).
FLOW_KEYS = {"A": "A_per_s", "omega": "omega_rad_per_s", "gamma_dot": "gamma_dot_per_s",
             "rate": "rate_per_s", "angle": "angle_deg", "gamma_amplitude": "gamma_amplitude",
             "shape": "shape", "flow_file": "flow_file", "flow_file_sha256": "flow_file_sha256"}


def read_raw(text):
    """The raw record's metadata (dict of text) and columns (name -> array)."""
    meta, lines = {}, text.splitlines()
    k = 0
    while k < len(lines) and lines[k].startswith("#"):
        key, _, value = lines[k][1:].partition(":")
        meta[key.strip()] = value.strip()
        k += 1
    names = lines[k].split(",")
    arr = np.loadtxt(io.StringIO("\n".join(lines[k + 1:])), delimiter=",", ndmin=2)
    return meta, {n: arr[:, j] for j, n in enumerate(names)}


def theta_T_of_stress(S11, S22, S12):
    """theta_T [deg], rpam's (the least compressive in-plane axis) from a tension-positive
    stress, unwrapped continuously (a branch jump of the axis is a half-turn)."""
    two = np.unwrap(np.arctan2(2.0 * np.asarray(S12, float), np.asarray(S11, float) - np.asarray(S22, float)))
    return np.degrees(0.5 * two)


def flow_L(fl, t):
    """The flow's in-plane velocity gradient L = D + W at ``t``: L11, L12, L21, L22 [1/s]."""
    D11, D22, D12, W12 = fl.rates(np.asarray(t, dtype=float))
    return D11, D12 + W12, D12 - W12, D22


def check_velgrad(cols, fl, rtol=VELGRAD_RTOL):
    """The largest relative difference between the velocity gradient YADE applied (columns
    L11 ... L33 of the raw record, at the times tL_s where it was evaluated) and the flow's
    L(t); ValueError naming the time and component when it exceeds ``rtol``. The
    out-of-plane shears must be 0 (plane strain); L33 is the servo's, not the flow's."""
    t = cols["tL_s"]
    want = dict(zip(("L11", "L12", "L21", "L22"), flow_L(fl, t)))
    scale = np.maximum(np.max(np.abs(np.stack(list(want.values()))), axis=0), 1e-300)
    worst = 0.0
    for name, w in want.items():
        rel = np.abs(cols[name] - w) / scale
        k = int(np.argmax(rel))
        worst = max(worst, float(rel[k]))
        if rel[k] > rtol:
            raise ValueError(f"velGrad {name} YADE applied at t = {float(t[k])!r} s is {float(cols[name][k])!r}, the "
                             f"flow's is {float(w[k])!r} (relative difference {rel[k]:.3g} > {rtol:g})")
    for name in ("L13", "L31", "L23", "L32"):
        bad = np.abs(cols[name]) > 0.0
        if bad.any():
            k = int(np.argmax(bad))
            raise ValueError(f"velGrad {name} YADE applied at t = {float(t[k])!r} s is {float(cols[name][k])!r}, "
                             "not 0 (plane strain)")
    return worst


def _fmt(x):
    return repr(float(x))


def postprocess(raw_text, fl, *, options=None, t_end=None, n_points=None, command="",
                wall_total_s=None):
    """rpam's measured-data CSV (its text) from YADE's raw record of a run of flow ``fl``.

    Checks the applied velocity gradient (:func:`check_velgrad`), computes theta_T from the
    recorded stress, theta_D and i from the flow, and writes the metadata: the flow in
    rpam's keys (so that ``rpam fit FILE --compare`` reads the loading), ``phi_deg`` (the
    mobilised in-plane friction angle, median of the second half: the phi a fit holds fixed
    unless told otherwise), ``theta0_deg`` = theta_D(0) (an isotropic assembly's first stress
    increment is coaxial with D), and the run's provenance.
    """
    meta, c = read_raw(raw_text)
    worst = check_velgrad(c, fl)
    t = c["t_s"]
    # the Love-Weber sum f_i l_j is symmetric only on average: its symmetric part is the stress
    for a, b in ("12", "13", "23"):
        c[f"S{a}{b}"] = 0.5 * (c[f"S{a}{b}"] + c[f"S{b}{a}"])
    S11, S22, S12, S33 = c["S11"], c["S22"], c["S12"], c["S33"]
    centre = -(S11 + S22) / 2.0
    radius = np.hypot((S11 - S22) / 2.0, S12)
    keep = radius > ISOTROPIC_FRACTION * np.median(radius)
    first = int(np.argmax(keep))
    keep[first:] = True  # drop only the leading isotropic records
    theta_D = np.degrees(fl.theta_D(t))
    th = theta_T_of_stress(S11, S22, S12)
    th = th[first:]
    # the branch: the first kept theta_T within +-90 deg of theta_D there
    th = th + 180.0 * np.round((theta_D[first] - th[0]) / 180.0)
    sel = slice(first, None)
    t, theta_D = t[sel], theta_D[sel]
    S = {k: c[k][sel] for k in ("S11", "S22", "S33", "S12", "S13", "S23")}
    p = -(S["S11"] + S["S22"] + S["S33"]) / 3.0
    dev = [S["S11"] + p, S["S22"] + p, S["S33"] + p]
    q = np.sqrt(1.5 * (dev[0] ** 2 + dev[1] ** 2 + dev[2] ** 2 + 2 * (S["S12"] ** 2 + S["S13"] ** 2 + S["S23"] ** 2)))
    sinphi = radius[sel] / centre[sel]
    fab = np.degrees(0.5 * np.unwrap(np.arctan2(2.0 * c["Fab12"][sel], c["Fab11"][sel] - c["Fab22"][sel])))
    fab = fab + 180.0 * np.round((th[0] + 90.0 - fab[0]) / 180.0)
    F = {k: c[k][sel] for k in ("F11", "F12", "F21", "F22", "F33")}
    half = t >= 0.5 * t[-1]
    phi_m = math.degrees(math.asin(min(0.999, float(np.median(sinphi[half])))))
    I = c["I"][sel]
    out = {
        "t_s": t, "theta_T_deg": th, "theta_D_deg": theta_D, "i_deg": theta_D - th,
        "p_kpa": p / 1e3, "q_over_p": q / p, "sin_phi_m": sinphi, "eps_v": np.log(c["V_over_V0"][sel]),
        "fabric_deg": fab, "Z": c["Z"][sel], "Z_mech": c["Zm"][sel], "inertial_number": I,
        "unbalanced": c["unbalanced"][sel], "L33_per_s": c["L33"][sel],
        **{k + "_kpa": v / 1e3 for k, v in S.items()}, **F,
    }
    o = options
    lines = [("rpam", rpam.__version__), ("source", "rpam dem: a YADE periodic-cell DEM run (issue 34)"),
             ("flow", fl.name)]
    for k, v in fl.solve_kwargs().items():
        if k != "flow" and v is not None:
            lines.append((FLOW_KEYS[k], str(v) if isinstance(v, str) else _fmt(v)))
    if fl.name == "table":
        lines.append(("flow_file_sha256", fl.sha256))
    lines += [("phi_deg", f"{phi_m:.4f}"), ("theta0_deg", _fmt(theta_D[0] if first == 0 else np.degrees(fl.theta_D(np.zeros(1)))[0]))]
    if t_end is not None:
        lines += [("t_end_s", _fmt(t_end)), ("n_points", str(int(n_points)))]
    lines += [("phi_deg_is", "the mobilised in-plane friction angle, asin of the median sin_phi_m over t >= t_end/2"),
              ("theta0_deg_is", "theta_D(0): the first stress increment of an isotropic assembly is coaxial with D"),
              ("stress_sign", "S*_kpa tension positive (YADE's utils.getStress); p_kpa compression positive"),
              ("theta_T_is", "the least compressive in-plane principal stress axis, atan2(2 S12, S11 - S22)/2, unwrapped"),
              ("rows_dropped", f"{first} leading records with an in-plane deviator below {ISOTROPIC_FRACTION:g} x its median (isotropic: theta_T undefined)"),
              ("velgrad_check", f"max relative difference {worst:.3g} between YADE's applied velGrad and the flow's L(t) (<= {VELGRAD_RTOL:g})")]
    if o is not None:
        for k in ("particles", "radius_mm", "radius_spread", "friction_deg", "packing", "young_mpa",
                  "stiffness_ratio", "damping", "p0_kpa", "hold", "seed"):
            lines.append((f"dem_{k}", str(getattr(o, k))))
    for k in ("yade_version", "density_kg_m3", "dt_s", "solid_fraction_p0", "Z_p0", "prep_steps", "flow_steps",
              "wall_prep_s", "wall_flow_s", "wall_s", "particle_steps_per_s"):
        if k in meta:
            lines.append((f"dem_{k}", meta[k]))
    if wall_total_s is not None:
        lines.append(("dem_wall_total_s", f"{wall_total_s:.1f}"))
    lines += [("dem_inertial_number_mean", f"{float(np.mean(I)):.3g}"),
              ("dem_inertial_number_max", f"{float(np.max(I)):.3g}"),
              ("dem_p_kpa_range", f"{float(np.min(p)) / 1e3:.4g} .. {float(np.max(p)) / 1e3:.4g}")]
    if command:
        lines.append(("command", command))
    buf = io.StringIO()
    for k, v in lines:
        buf.write(f"# {k}: {v}\n")
    names = list(out)
    buf.write(",".join(names) + "\n")
    arr = np.column_stack([np.asarray(out[n], dtype=float) for n in names])
    for row in arr:
        buf.write(",".join(repr(float(x)) for x in row) + "\n")
    return buf.getvalue()


def quasi_static_warning(text_or_meta, limit=1e-3):
    """The warning line when a run's largest inertial number exceeds ``limit``, else None."""
    meta = text_or_meta
    if isinstance(text_or_meta, str):
        meta = {}
        for line in text_or_meta.splitlines():
            if not line.startswith("#"):
                break
            k, _, v = line[1:].partition(":")
            meta[k.strip()] = v.strip()
    I = float(meta.get("dem_inertial_number_max", "nan"))
    if I > limit:
        return (f"warning: inertial number I = {I:.3g} > {limit:g}: the run is not quasi-static; "
                "use a smaller rate (A, gamma_dot) or a smaller --density-kg-m3 / --inertial-number "
                "(density scaling)")
    return None


def write_atomic(path, text):
    """Write ``text`` to ``path`` through a temporary name in the same folder."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".rpam-dem-", dir=folder)
    umask = os.umask(0)
    os.umask(umask)
    try:
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp's 0600 would make the output private
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
