"""Measures of a solution: the deviation i averaged over a window of rotation (section 4.6),
and the response classifier (locked / slipping) behind the paper's "stable delayed" and
"very oscillating, very delayed".

Degrees at the boundary.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._solving.validate import ParameterError, real_scalar

__all__ = ["window_mean_i", "rotation_of", "mean_deviation", "classify", "Response"]

#: Rotation of the strain-rate axes over one period of the designed field [deg]: the rates
#: (9) repeat when 2 omega t grows by 2 pi, i.e. when theta_D has turned by 180 deg.
FORCING_PERIOD_DEG = 180.0

#: A change of i by at least this much [deg] between two instants one forcing period apart
#: counts as a slip.  A locked response repeats itself each period (the change tends to 0);
#: one slip of the stress axis relative to the strain-rate axes changes i by 180 deg.
SLIP_THRESHOLD_DEG = 90.0


def rotation_of(result):
    """Total rotation of the strain-rate axes ``|theta_D - theta_D^0|`` [deg] at each sample."""
    return np.abs(np.asarray(result.theta_D) - float(result.theta_D[0]))


def _window(window):
    try:
        lo, hi = (real_scalar("window", w) for w in window)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ParameterError):
            raise
        raise ParameterError("window", window, "two rotations [deg], low <= high") from None
    if not 0.0 <= lo < hi:
        raise ParameterError("window", window, "0 <= low < high [deg]")
    return lo, hi


def window_mean_i(result, window=(120.0, 720.0)):
    """The deviation i averaged over a window of rotation of the strain-rate axes.

    Parameters
    ----------
    result : Result
        A solution of a single-curve model (not the free-rotating band).
    window : (float, float)
        The rotation ``|theta_D - theta_D^0|`` [deg] over which i is averaged, low <= high;
        the paper's section 4.6 uses 120 to 720 deg.

    Returns
    -------
    float
        Time average (trapezoidal) of i [deg] over the samples inside the window.

    Raises
    ------
    ParameterError
        If the window is not an interval of rotation that the result covers, or the
        model has no single curve (band) or no real solution inside the window.
    """
    lo, hi = _window(window)
    if result.i is None:
        raise ParameterError("model", result.model, "a model with one theta_T curve (not the band)")
    rot = rotation_of(result)
    if rot[-1] < hi * (1 - 1e-9) and rot.max() < hi * (1 - 1e-9):
        raise ParameterError(
            "window", window,
            f"a window inside the rotation this result covers, 0 to {rot.max():.6g} deg",
        )
    sel = (rot >= lo * (1 - 1e-12)) & (rot <= hi * (1 + 1e-12))
    valid = ~np.ma.getmaskarray(result.i)
    if sel.sum() < 2 or not valid[sel].all():
        raise ParameterError(
            "window", window, "a window where the model has a real solution at every sample"
        )
    t = np.asarray(result.t)[sel]
    i = np.asarray(result.i.filled(np.nan))[sel]
    return float(np.trapezoid(i, t) / (t[-1] - t[0]))


def mean_deviation(
    model="revised-double-shearing",
    *,
    phi,
    h=None,
    theta0=45.0,
    A=None,
    omega=None,
    window=(120.0, 720.0),
    n_points=None,
    method="adaptive",
    dt=None,
):
    """The deviation i averaged over a window of rotation, solving as long as the window needs.

    The procedure of section 4.6: start at theta_T^0, let the strain-rate axes turn beyond the
    window's end, average i = theta_D - theta_T over 120 deg <= ``|theta_D - theta_D^0|`` <= 720 deg.

    Parameters
    ----------
    model : str
        ``revised-double-shearing`` (default), ``double-shearing`` or ``cosserat``.
    phi : float or array_like
        Angle of internal friction [deg].
    h : float or array_like, optional
        Parameter of the revised model [-] (required for it).
    theta0 : float or array_like
        Initial stress angle theta_T^0 [deg], default 45.
    A : float, optional
        Rate amplitude of the RPAM field [1/s], default 0.04 pi.
    omega : float, optional
        Angular rate of the RPAM field [rad/s], default 0.1 pi; must not be 0.
    window : (float, float)
        Rotation ``|theta_D - theta_D^0|`` [deg] averaged over, default (120, 720).
    n_points : int, optional
        Samples of each solution; default 10 per 3 deg of rotation (window edges on samples).
    method, dt
        As in :func:`rpam.solve`: ``adaptive`` (default) or the paper's ``euler`` with step dt [s].

    Returns
    -------
    float or ndarray
        Averaged i [deg]; an array of the broadcast shape of (phi, h, theta0) when any is an array.

    Notes
    -----
    The duration is t_end = window_high / ``|omega|`` (40 s for 720 deg at omega = 0.1 pi).  The
    average is a plain mean whatever the response: on a slipping response (see :func:`classify`)
    it grows with the window and is not a property of the material.

    Examples
    --------
    >>> round(mean_deviation(phi=35, h=2.0), 2)
    -23.73
    """
    lo, hi = _window(window)
    batch = window_batch(
        model, phi=phi, h=h, theta0=theta0, A=A, omega=omega, window=(lo, hi),
        n_points=n_points, method=method, dt=dt,
    )
    out = np.array([window_mean_i(r, (lo, hi)) for r in batch])
    shape = np.broadcast_shapes(*(np.shape(x) for x in (phi, h, theta0) if x is not None))
    return float(out[0]) if shape == () else out.reshape(shape)


def window_batch(model, *, phi, h=None, theta0=45.0, A=None, omega=None, window=(120.0, 720.0),
                 n_points=None, method="adaptive", dt=None):
    """solve_batch over just the duration a window of rotation needs (t_end = high / ``|omega|``)."""
    from .._solving.solve import DEFAULTS, solve_batch
    from .._solving.validate import in_range

    lo, hi = _window(window)
    om = DEFAULTS["omega"] if omega is None else in_range("omega", omega)
    if om == 0.0:
        raise ParameterError("omega", omega, "omega != 0: the strain-rate axes must turn")
    t_end = math.radians(hi) / abs(om)
    if n_points is None and method == "adaptive":
        n_points = int(math.ceil(hi / 0.3)) + 1
    return solve_batch(
        model, phi=phi, h=h, theta0=theta0, A=A, omega=om, t_end=t_end,
        n_points=n_points, method=method, dt=dt,
    )


@dataclass(frozen=True)
class Response:
    """What a solution does after its transient: locked to theta_D, or slipping.

    Attributes
    ----------
    state : {"locked", "slipping"}
        ``locked``: i is bounded and repeats itself each forcing period (theta_T follows
        theta_D, the paper's "stable delayed").  ``slipping``: i changes by at least
        :data:`SLIP_THRESHOLD_DEG` between two instants one forcing period apart, i.e. the
        stress axes lose whole half-turns against the strain-rate axes (the paper's "very
        oscillating, very delayed").
    mean_i : float
        i [deg] averaged (in time) after the transient.
    spread_i : float
        max - min of i [deg] after the transient.
    drift_deg_per_turn : float
        Change of i [deg] per full turn (360 deg) of theta_D, measured between instants a
        whole number of forcing periods apart (0 for a converged locked response; about
        -360 deg per turn when theta_T stays put while theta_D turns).
    max_period_change : float
        Largest ``|i(t) - i(t - one forcing period)|`` [deg] after the transient: the criterion.
    last_period_change : float
        ``|i(end) - i(end - one forcing period)|`` [deg]: near 0 once a locked response has
        settled on its periodic path; still several degrees when it converges slowly (close
        to the lock threshold).
    slips : int
        Whole slips (180 deg of i each) over the measured periods, round(``|drift|`` / 180).
    transient_deg : float
        Rotation [deg] discarded at the start.
    rotation_deg : (float, float)
        The rotation measured over, (transient_deg, end of the result).
    periods : int
        Whole forcing periods (180 deg of rotation) after the transient.
    """

    state: str
    mean_i: float
    spread_i: float
    drift_deg_per_turn: float
    max_period_change: float
    last_period_change: float
    slips: int
    transient_deg: float
    rotation_deg: tuple
    periods: int

    @property
    def locked(self) -> bool:
        return self.state == "locked"


def classify(result, *, transient_deg=120.0, threshold_deg=SLIP_THRESHOLD_DEG):
    """Classify a solution under the designed field as ``locked`` or ``slipping``.

    Parameters
    ----------
    result : Result
        A single-curve solution under the RPAM flow (not the band), covering at least one
        forcing period (180 deg of rotation) beyond the transient.
    transient_deg : float
        Rotation ``|theta_D - theta_D^0|`` [deg] discarded as the transient (default 120, as the
        paper's section 4.6 discards the first 120 deg).
    threshold_deg : float
        A change of i over one forcing period at least this large [deg] is a slip
        (default 90: half a slip; a locked response's change tends to 0).

    Returns
    -------
    Response

    Notes
    -----
    Under the designed field the rates (9) repeat every 180 deg of rotation of theta_D (one
    forcing period P).  A locked response converges to a periodic i(t): i(t) - i(t - P) -> 0.
    A slipping one advances by whole slips: each changes i by 180 deg (the stress axis turns
    half a turn less than the strain-rate axes; axes are 180-degree periodic).  The criterion

        slipping  <=>  max over t after the transient + P of ``|i(t) - i(t - P)|`` >= threshold_deg

    is therefore far from both cases (0 against 180 deg).  It is a finite-time test: close to
    the lock threshold a slipping response waits ever longer between slips, and a slip later
    than the end of the result is not seen (see docs/theory.md for the exact threshold, a
    property of the dimensionless equation).

    Examples
    --------
    >>> from rpam import solve
    >>> classify(solve("revised-double-shearing", phi=35, h=2.0)).state
    'locked'
    >>> classify(solve("double-shearing", phi=35)).state
    'slipping'
    """
    if result.i is None:
        raise ParameterError("model", result.model, "a model with one theta_T curve (not the band)")
    if result.flow != "rpam":
        raise ParameterError("flow", result.flow, "'rpam': the classifier needs turning axes")
    tr = real_scalar("transient_deg", transient_deg)
    if tr < 0:
        raise ParameterError("transient_deg", transient_deg, "transient_deg >= 0 [deg]")
    thr = real_scalar("threshold_deg", threshold_deg)
    if not 0 < thr < 180:
        raise ParameterError("threshold_deg", threshold_deg, "0 < threshold_deg < 180 [deg]")
    rot = rotation_of(result)
    P = FORCING_PERIOD_DEG
    end = float(rot[-1])
    if end < tr + P * (1 - 1e-9):
        raise ParameterError(
            "result", f"<rotation 0 to {end:.6g} deg>",
            f"a solution covering at least transient_deg + 180 = {tr + P:g} deg of rotation "
            "(one forcing period after the transient)",
        )
    sel = rot >= tr * (1 - 1e-12)
    if np.ma.getmaskarray(result.i)[sel].any():
        raise ParameterError(
            "result", result.model, "a solution that is real at every sample after the transient"
        )
    t = np.asarray(result.t)[sel]
    r = rot[sel]
    i = np.asarray(result.i.filled(np.nan))[sel]
    mean_i = float(np.trapezoid(i, t) / (t[-1] - t[0])) if t.size > 1 else float(i[0])
    spread = float(i.max() - i.min())
    # i one forcing period earlier, interpolated on the rotation (monotone under rpam)
    later = r >= tr + P * (1 - 1e-12)
    earlier = np.interp(r[later] - P, r, i)
    change = np.abs(i[later] - earlier)
    max_change = float(change.max()) if change.size else 0.0
    periods = int(math.floor((end - tr) / P + 1e-9))
    i_end = float(i[-1])
    i_then = float(np.interp(end - periods * P, r, i))
    drift = (i_end - i_then) / (periods * P) * 360.0
    return Response(
        state="slipping" if max_change >= thr else "locked",
        mean_i=mean_i,
        spread_i=spread,
        drift_deg_per_turn=float(drift),
        max_period_change=max_change,
        last_period_change=float(change[-1]) if change.size else 0.0,
        slips=int(round(abs(i_end - i_then) / 180.0)),
        transient_deg=tr,
        rotation_deg=(tr, end),
        periods=periods,
    )
