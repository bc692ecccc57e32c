"""The soil element itself: its deformation, its stress state at yield, the slip lines and
the two Mohr circles, for the teaching view and ``rpam animate``.

Angles are degrees at the public boundary (arguments and returned angles), radians inside.

Sign conventions
----------------
- **Strain rate** is the paper's D (eq 3): extension positive. theta_D is the axis of the
  algebraically greatest principal strain rate (the major stretching), eq (7b).
- **theta_T** is the paper's "major principal stress axis". The paper (after Spencer) takes
  tension positive, so its major principal stress is the algebraically greatest, i.e. the
  *least compressive* one. The stress characteristics S1, S2 at theta_T -/+ (pi/4 + phi/2)
  to the X axis (§2, text before eq 21) hold with that reading and only with it: their faces
  are then the points where the stress circle touches the Coulomb lines (tested). Read
  with compression positive (soil mechanics), theta_T is the axis of the **minor**
  principal stress sigma_3, and the major compression sigma_1 acts at theta_T + 90 deg;
  the slip lines make +/-(45 deg - phi/2) with sigma_1, the familiar Mohr-Coulomb result.
  The coaxial model, theta_T = theta_D, so puts the least compression along the greatest
  stretching, and the plastic work sigma:D = 2 p sin(phi) D_I is positive.
- **Stress** returned here is compression positive and normalised by the mean stress p
  (a rigid-plastic cohesionless material at yield): Mohr circle centre p, radius p sin phi,
  Coulomb lines tau = +/- sigma tan phi.
- **Mohr circles**: the point of a face (a line of the plane) at angle alpha to X, with unit
  direction s = (cos alpha, sin alpha) and normal n = (-sin alpha, cos alpha), is
  (n.S.n, s.S.n) for a symmetric tensor S (stress, or strain rate). With that convention the
  pole of the circle is the point (S11, S12) and the pole construction holds on both circles:
  the line through the pole at angle alpha meets the circle again at the point of the face
  at alpha. The X-face (normal along X) is the point (S11, -S12).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, NamedTuple

import numpy as np
from scipy.integrate import solve_ivp

from .._solving.flows import Flow, flow_of_params
from .._solving.kept import Kept
from .._solving.validate import ParameterError, in_range

__all__ = ["deformation_gradient", "DeformationGradient", "stress_state", "StressState",
           "characteristics", "face_point", "mohr_circle", "MohrCircle", "coulomb_points",
           "axis_segments", "element_frames", "ElementFrames", "SQUARE"]

#: The undeformed sample: the unit square centred on the origin, closed (5 vertices, X and Y).
SQUARE = (np.array([-0.5, 0.5, 0.5, -0.5, -0.5]), np.array([-0.5, -0.5, 0.5, 0.5, -0.5]))
#: F depends on the flow and the times only (not on the model, phi, h, theta0): the last
#: F_KEPT are kept, read-only, so that the element view's frames cost no integration while
#: only a model's parameter moves (the explorer's sliders).
F_KEPT = 8
_F_KEPT = Kept(F_KEPT)
_RTOL, _ATOL = 3e-14, 1e-16  # DOP853: det F = 1 to ~1e-13 over the RPAM field


class DeformationGradient(NamedTuple):
    """F(t) [-] at the sample times: dF/dt = L F, F(0) = I, L = D + W."""

    F11: np.ndarray
    F12: np.ndarray
    F21: np.ndarray
    F22: np.ndarray

    def det(self):
        """det F [-] (1 for the isochoric flows)."""
        return self.F11 * self.F22 - self.F12 * self.F21


def _flow_of(result):
    p = result.params
    return flow_of_params(result.flow, p)  # a table is read again (its SHA-256 checked)


def velocity_gradient(flow, t):
    """L11, L12, L21, L22 [1/s] of ``flow`` at ``t`` [s]: L = D + W with W12 = -W21,
    so L12 = D12 + W12 and L21 = D12 - W12 (eq 3)."""
    D11, D22, D12, W12 = flow.rates(t)
    return D11, D12 + W12, D12 - W12, D22


def deformation_gradient(source, t=None):
    """The deformation gradient F(t) of the flow of a result (or of a :class:`Flow`).

    dF/dt = L F, F(0) = I, with L = D + W from the flow's rates (eqs 3, 9), integrated with
    DOP853 (rtol 3e-14). For the isochoric flows det F = 1 (Liouville: d(det F)/dt =
    tr(L) det F = 0). Simple shear gives F = [[1, gamma_dot t], [0, 1]]; under the RPAM
    field (L21 = 0) F11 = exp(E11), F22 = exp(-E11), F21 = 0.

    Parameters
    ----------
    source : Result or Flow
        A result of :func:`rpam.solve` (its flow and sample times are used), or a flow.
    t : array_like, optional
        Times [s], increasing, >= 0. Default: the result's sample times.

    Returns
    -------
    DeformationGradient
        F11, F12, F21, F22 [-] at ``t`` (read-only arrays; the last few are kept per flow
        and times, :data:`F_KEPT`).
    """
    if isinstance(source, Flow):
        flow = source
        if t is None:
            raise ParameterError("t", None, "sample times [s] (needed with a Flow)")
    else:
        flow = _flow_of(source)
        if t is None:
            t = source.t
    t = np.asarray(t, dtype=float).ravel()
    if t.size == 0 or not np.all(np.isfinite(t)) or t[0] < 0 or np.any(np.diff(t) < 0):
        raise ParameterError("t", "not increasing from >= 0", "increasing sample times >= 0 [s]")

    key = flow.cache_key() if hasattr(flow, "cache_key") else None
    if key is not None:
        key = (type(flow).__name__, key, t.tobytes())
        hit = _F_KEPT.get(key)
        if hit is not None:
            return hit

    def rhs(tt, y):
        L11, L12, L21, L22 = velocity_gradient(flow, tt)
        F11, F12, F21, F22 = y
        return [L11 * F11 + L12 * F21, L11 * F12 + L12 * F22,
                L21 * F11 + L22 * F21, L21 * F12 + L22 * F22]

    y0 = [1.0, 0.0, 0.0, 1.0]
    if t[-1] == 0.0:
        Y = np.tile(np.array(y0)[:, None], (1, t.size))
    else:
        sol = solve_ivp(rhs, (0.0, float(t[-1])), y0, method="DOP853", t_eval=t,
                        rtol=_RTOL, atol=_ATOL)
        if not sol.success:  # pragma: no cover - the rates are smooth and bounded
            raise RuntimeError(f"deformation gradient: {sol.message}")
        Y = sol.y
    out = DeformationGradient(*(np.array(Y[k]) for k in range(4)))
    for a in out:
        a.setflags(write=False)
    if key is not None:
        _F_KEPT.put(key, out)
    return out


class StressState(NamedTuple):
    """A stress state at yield, compression positive, normalised by the mean stress p."""

    sigma11: np.ndarray
    sigma22: np.ndarray
    sigma12: np.ndarray
    centre: np.ndarray  #: the Mohr circle's centre, p
    radius: np.ndarray  #: p sin(phi)
    theta_1: np.ndarray  #: axis of the major compression sigma_1 [deg]: theta_T + 90
    theta_3: np.ndarray  #: axis of the minor compression sigma_3 [deg]: theta_T


def stress_state(theta_T, phi, p=1.0):
    """The stress of a rigid-plastic cohesionless material at yield whose (paper's) major
    principal stress axis is at ``theta_T``: compression positive, in units of ``p``.

    The paper's theta_T is the algebraically greatest principal stress with tension positive
    (the least compression, see the module's notes), so sigma_3 = p (1 - sin phi) acts along
    theta_T and sigma_1 = p (1 + sin phi) along theta_T + 90 deg. In components::

        sigma11 = p (1 - sin phi cos 2 theta_T)
        sigma22 = p (1 + sin phi cos 2 theta_T)
        sigma12 = -p sin phi sin 2 theta_T

    Parameters
    ----------
    theta_T : array_like
        The paper's major principal stress axis [deg] (NaN passes through).
    phi : float
        Angle of internal friction [deg], 0 < phi <= 90.
    p : float
        Mean stress (compression positive) [any unit, > 0]; 1 gives stresses over p.
    """
    ph = np.radians(in_range("phi", phi))
    if not (np.isfinite(p) and p > 0):
        raise ParameterError("p", p, "p > 0 (the mean stress, compression positive)")
    th = np.radians(np.asarray(theta_T, dtype=float))
    R = p * np.sin(ph)
    c2, s2 = np.cos(2 * th), np.sin(2 * th)
    deg = np.degrees(th)
    return StressState(p - R * c2, p + R * c2, -R * s2, np.full_like(th, p), np.full_like(th, R),
                       deg + 90.0, deg)


def characteristics(theta_T, phi):
    """The stress characteristics (slip lines) S1, S2 [deg to the X axis]:
    theta_T - (45 + phi/2) and theta_T + (45 + phi/2) (§2, before eq 21).

    With compression positive they make -/+(45 - phi/2) with sigma_1 (at theta_T + 90) and
    are the faces on which the Coulomb condition ``|tau|`` = sigma tan phi holds."""
    half = 45.0 + 0.5 * in_range("phi", phi)
    th = np.asarray(theta_T, dtype=float)
    return th - half, th + half


def face_point(S11, S22, S12, alpha):
    """The point (normal, shear) of the face at ``alpha`` [deg to X] on the Mohr circle of the
    symmetric tensor S: (n.S.n, s.S.n) with s = (cos alpha, sin alpha), n = (-sin alpha,
    cos alpha). Arrays broadcast."""
    a = np.radians(np.asarray(alpha, dtype=float))
    c, s = np.cos(a), np.sin(a)
    S11, S22, S12 = (np.asarray(x, dtype=float) for x in (S11, S22, S12))
    normal = S11 * s * s - 2.0 * S12 * s * c + S22 * c * c
    shear = (S22 - S11) * s * c + S12 * (c * c - s * s)
    return normal, shear


class MohrCircle(NamedTuple):
    """The Mohr circle of a symmetric 2x2 tensor, with its pole and X-face point."""

    centre: np.ndarray
    radius: np.ndarray
    pole_normal: np.ndarray
    pole_shear: np.ndarray
    x_normal: np.ndarray  #: the face whose normal is X: (S11, -S12)
    x_shear: np.ndarray


def mohr_circle(S11, S22, S12):
    """Centre (S11 + S22)/2, radius sqrt(((S11 - S22)/2)^2 + S12^2), pole (S11, S12) and
    X-face point (S11, -S12) (the face convention of :func:`face_point`). For the strain
    rate, pass D11, D22, D12 (extension positive); for the stress, the components of
    :func:`stress_state` (compression positive)."""
    S11, S22, S12 = (np.asarray(x, dtype=float) for x in (S11, S22, S12))
    return MohrCircle(0.5 * (S11 + S22), np.hypot(0.5 * (S11 - S22), S12), S11, S12, S11, -S12)


def coulomb_points(phi, p=1.0):
    """Where the stress circle (centre p, radius p sin phi) touches the Coulomb lines
    tau = +/- sigma tan phi: normal p cos^2 phi, shear -/+ p sin phi cos phi (the faces of
    S1 and S2, in that order)."""
    ph = np.radians(in_range("phi", phi))
    n = p * np.cos(ph) ** 2
    t = p * np.sin(ph) * np.cos(ph)
    return (n, -t), (n, t)


def axis_segments(theta, length=1.0):
    """End points of lines through the origin at angles ``theta``: the crosses of the
    principal axes and the slip lines drawn on the element.

    Parameters
    ----------
    theta : float or array_like
        The lines' angles from the x axis [deg], anticlockwise.
    length : float
        Each line's total length, centred on the origin (the element's units).

    Returns
    -------
    x0, y0, x1, y1 : ndarray
        The two end points of each line, of the shape of ``theta``.

    Examples
    --------
    >>> [round(float(v), 6) for v in rpam.axis_segments(90.0, 2.0)]
    [-0.0, -1.0, 0.0, 1.0]
    """
    th = np.radians(np.asarray(theta, dtype=float))
    dx, dy = 0.5 * length * np.cos(th), 0.5 * length * np.sin(th)
    return -dx, -dy, dx, dy


@dataclass(frozen=True, eq=False)
class ElementFrames:
    """What the element view draws, sampled at the frame times (all from rpam; the browser
    only picks frame k). Arrays have the frame index first.

    Attributes
    ----------
    t : ndarray (n,)
        Frame times [s].
    square_x, square_y : ndarray (n, 5)
        The unit square carried by F(t) (closed polygon) [-].
    arrows : ndarray (n, 4, m)
        Velocity arrows of v = L x at m fixed points: x0, y0, x1, y1 (x1 = x0 + scale v).
    theta_D : ndarray (n,)
        Principal strain-rate axis [deg].
    theta_T : Mapping[str, ndarray (n,)]
        Each single-curve model's theta_T [deg] (NaN where it has no real solution).
    i : Mapping[str, ndarray (n,)]
        Each single-curve model's deviation i = theta_D - theta_T [deg] (NaN likewise).
    wedge : ndarray (n, 2) or None
        The free-rotating wedge of admissible stress axes theta_D -/+ phi/2 [deg].
    stress : Mapping[str, MohrCircle]
        Each model's stress circle (compression positive, over p), per frame.
    slip : Mapping[str, tuple of ndarray (n,)]
        Each model's slip lines S1, S2 [deg].
    rate : MohrCircle
        The strain-rate circle (extension positive) [1/s], per frame.
    D : tuple of ndarray (n,)
        D11, D22, D12 [1/s] per frame (for :func:`face_point` on the strain-rate circle).
    phi : float
        The angle of friction the stress circles are drawn for [deg].
    arrow_scale : float
        Seconds of motion an arrow shows (x1 = x0 + arrow_scale v) [s].
    """

    t: np.ndarray
    square_x: np.ndarray
    square_y: np.ndarray
    arrows: np.ndarray
    theta_D: np.ndarray
    theta_T: Mapping[str, np.ndarray]
    i: Mapping[str, np.ndarray]
    wedge: np.ndarray | None
    stress: Mapping[str, MohrCircle]
    slip: Mapping[str, tuple]
    rate: MohrCircle
    D: tuple
    phi: float
    arrow_scale: float

    def __len__(self):
        return self.t.size


def _nan_masked(a):
    return np.ma.filled(np.ma.asarray(a, dtype=float), np.nan)


def element_frames(results, t, *, phi=None, grid=5, extent=1.5):
    """Sample everything the element view draws at the frame times ``t`` [s].

    Parameters
    ----------
    results : Mapping[str, Result]
        One result per model (one flow shared by all): single-curve models give a stress
        cross, circle and slip lines; the free-rotating band gives the wedge.
    t : array_like
        Frame times [s], increasing, within the results' span; each frame takes the sample
        nearest to its time.
    phi : float, optional
        Angle of friction [deg] of the circles; default the first result's.
    grid, extent : int, float
        The velocity arrows sit on a grid x grid lattice over [-extent, extent]^2 [-].
    """
    results = dict(results)
    if not results:
        raise ParameterError("results", "{}", "at least one model's result")
    first = next(iter(results.values()))
    tt = np.asarray(first.t)
    t = np.asarray(t, dtype=float).ravel()
    if t.size == 0 or not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0) or t[0] < tt[0] \
            or t[-1] > tt[-1] * (1 + 1e-12):
        raise ParameterError("t", "outside the solution", f"increasing times in [0, {tt[-1]:g}] [s]")
    k = np.clip(np.searchsorted(tt, t), 0, tt.size - 1)
    km = np.clip(k - 1, 0, tt.size - 1)
    k = np.where(np.abs(tt[km] - t) <= np.abs(tt[k] - t), km, k)
    ts = tt[k]
    flow = _flow_of(first)
    F = deformation_gradient(flow, ts)
    sx = F.F11[:, None] * SQUARE[0] + F.F12[:, None] * SQUARE[1]
    sy = F.F21[:, None] * SQUARE[0] + F.F22[:, None] * SQUARE[1]
    g = np.linspace(-extent, extent, grid)
    gx, gy = (a.ravel() for a in np.meshgrid(g, g))
    L11, L12, L21, L22 = (np.asarray(x, dtype=float) * np.ones_like(ts) for x in velocity_gradient(flow, ts))
    # the longest arrow about two thirds of the grid spacing: |v| <= max|L_ij| * 2 extent, with
    # max|L_ij| over the whole solution, so that a frame looks the same whichever are asked for
    L_all = np.abs(np.asarray([np.asarray(x, dtype=float) * np.ones_like(tt) for x in velocity_gradient(flow, tt)]))
    scale = (g[1] - g[0]) / max(float(np.max(L_all)) * extent * 3.0, 1e-300)
    vx = L11[:, None] * gx + L12[:, None] * gy
    vy = L21[:, None] * gx + L22[:, None] * gy
    arrows = np.stack([np.broadcast_to(gx, vx.shape), np.broadcast_to(gy, vy.shape),
                       gx + scale * vx, gy + scale * vy], axis=1)
    if phi is None:  # the first result that has one (the coaxial model needs none)
        phi = next((r.params["phi"] for r in results.values() if r.params.get("phi") is not None), None)
        if phi is None:
            raise ParameterError("phi", None, "an angle of friction [deg] for the stress circles "
                                 "(none of the results has one: pass phi)")
    phi = in_range("phi", phi)
    D11, D22, D12, _ = (np.asarray(x, dtype=float) * np.ones_like(ts) for x in flow.rates(ts))
    theta_D = np.asarray(first.theta_D)[k]
    out_T, out_i, stress, slip, wedge = {}, {}, {}, {}, None
    for model, r in results.items():
        if r.is_band:
            wedge = np.stack([theta_D - 0.5 * phi, theta_D + 0.5 * phi], axis=1)
            continue
        th = _nan_masked(r.theta_T)[k]
        out_T[model] = th
        out_i[model] = _nan_masked(r.i)[k]
        st = stress_state(th, phi)
        stress[model] = mohr_circle(st.sigma11, st.sigma22, st.sigma12)
        slip[model] = characteristics(th, phi)
    return ElementFrames(ts, sx, sy, arrows, theta_D, out_T, out_i, wedge, stress, slip,
                         mohr_circle(D11, D22, D12), (D11, D22, D12), phi, float(scale))
