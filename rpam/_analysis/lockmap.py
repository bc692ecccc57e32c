"""The dimensionless lock map: the rate models under the designed field as one forced
phase equation, its rotation number, lock boundary and locked mean deviation.

Under the RPAM field (8) the double-shearing model (28) and the revised model (30) are,
with u = 2 (theta_T + omega t) and tau = 2 omega t,

    du/dtau = 1 + a cos u - b cos tau,        i = pi/4 - u/2,

    b = A / omega,   a = b h / sin(phi) (revised),   a = -b / sin(phi) (double-shearing),

so i as a function of the rotation ``|theta_D - theta_D^0|`` = omega t = tau/2 depends on
(a, b, theta_T^0) only. See docs/theory.md. Angles are degrees at this boundary.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._solving import validate as V
from .._solving.result import read_only
from .._solving.validate import ParameterError

__all__ = ["reduction", "sin_phi_star", "h_from_a", "RotationNumber", "rotation_number", "lock_boundary",
           "mean_i_ab", "a_for_mean_i", "h_for_mean_i", "LOCK_WINDOW", "LockMap", "lock_map",
           "default_lock_map", "LockPoint", "where"]

#: The rotation window of section 4.6 (Fig 6) [deg of ``|theta_D - theta_D^0|``].
LOCK_WINDOW = (120.0, 720.0)

#: Bounds of the reduced numbers (they bound the work of one cell).
A_MAX = 1.0e4  # |a|; the map itself takes |a| <= MAP_A_MAX
MAP_A_MAX = 100.0
B_MAX = 50.0
WINDOW_MAX = 36000.0  # deg of rotation (100 turns)
MAP_N_MAX = 2000  # points per axis
ROTATION_TOL = 1e-6  # target of the rho error estimate

MEAN_TOL = 1e-5  # [deg] target of the mean i error estimate (the map: MAP_MEAN_TOL)
MAP_MEAN_TOL = 1e-3

# RK4 steps per forcing period per unit rate (1 + |a| + b)/2 to start from: rho
# (monodromy), mean i; each doubles until its error estimate meets its tolerance.
_BASE_RHO = 64
_BASE_MEAN = 16
_SCAN = 400  # scan points of [0, 1 + b] before bisection of the lock boundary


def _k():
    from . import lockmap_kernels as _lockmap_kernels

    return _lockmap_kernels


# --- validation ------------------------------------------------------------------------
def _a_value(a, bound=A_MAX):
    v = V.real_scalar("a", a)
    if abs(v) > bound:
        raise ParameterError("a", a, f"|a| <= {bound:g}")
    return v


def _b_value(b):
    v = V.real_scalar("b", b)
    if not 0.0 <= v <= B_MAX:
        raise ParameterError("b", b, f"0 <= b <= {B_MAX:g} (b = A/omega)")
    return v


def _window_value(window):
    try:
        lo, hi = (V.real_scalar("window", w) for w in window)
    except ParameterError:
        raise
    except (TypeError, ValueError):
        raise ParameterError("window", window, "two rotations [deg], 0 <= low < high") from None
    if not 0.0 <= lo < hi <= WINDOW_MAX:
        raise ParameterError("window", window, f"0 <= low < high <= {WINDOW_MAX:g} [deg]")
    return lo, hi


def _tau_window(window):
    """The rotation window [deg] as an interval of tau [rad]: rotation omega t = tau / 2."""
    lo, hi = _window_value(window)
    return 2.0 * math.radians(lo), 2.0 * math.radians(hi)


def _tol_u(tol_deg):
    """A tolerance on the mean i [deg] as one on the mean u [rad] (i = pi/4 - u/2)."""
    return 2.0 * math.radians(tol_deg)


def _u0(theta0):
    """u(0) = 2 theta_T^0 [rad] (theta_D^0 = 45 deg, omega t = 0)."""
    return 2.0 * math.radians(V.in_range("theta0", theta0))


def _ab_arrays(a, b, a_bound=A_MAX):
    a_arr, b_arr = np.broadcast_arrays(np.asarray(a, dtype=object), np.asarray(b, dtype=object))
    if a_arr.size > V.MAX_BATCH:
        raise ParameterError("a, b", f"<{a_arr.size} points>", f"at most {V.MAX_BATCH} points")
    af = np.array([_a_value(x, a_bound) for x in a_arr.ravel()], dtype=float)
    bf = np.array([_b_value(x) for x in b_arr.ravel()], dtype=float)
    return af, bf, a_arr.shape


def _out(x, shape):
    return float(x[0]) if shape == () else x.reshape(shape)


# --- the reduction -------------------------------------------------------------------------
def _field(A, omega):
    """(A [1/s], omega [rad/s], b = A / omega), defaults of section 4 filled in."""
    from .._solving.solve import DEFAULTS

    A = DEFAULTS["A"] if A is None else V.in_range("A", A)
    omega = DEFAULTS["omega"] if omega is None else V.in_range("omega", omega)
    if omega <= 0.0:
        raise ParameterError(
            "omega", omega, "0 < omega <= 100 [rad/s] (the reduction runs tau = 2 omega t forward)"
        )
    b = A / omega
    if b > B_MAX:
        raise ParameterError("A", A, f"A / omega <= {B_MAX:g} (here b = {b:.6g})")
    return A, omega, b


def _chi_value(chi, phi):
    """chi [deg] checked against phi (0 <= chi < phi), or 0.0 for None."""
    return 0.0 if chi is None else V.chi_value(chi, phi)


def sin_phi_star(phi, chi=None):
    """sin(phi*) = sin(phi - chi) / cos(chi): the dilatant rate equations (17b), (25b) are
    the incompressible ones (18b), (26b) with sin(phi) replaced by it (docs/theory.md §5).
    Angles [deg]; chi None or 0 gives sin(phi)."""
    c = math.radians(_chi_value(chi, phi))
    return math.sin(math.radians(phi) - c) / math.cos(c)


def reduction(model, *, phi, h=None, A=None, omega=None, chi=None):
    """The reduced numbers (a, b) of a rate model under the designed field.

    Parameters
    ----------
    model : {"double-shearing", "revised-double-shearing"}
        A rate model of :data:`rpam.MODELS`.
    phi : float
        Angle of internal friction [deg], 1e-6 <= phi <= 90.
    h : float, optional
        Parameter of the revised model [-], h >= 0 (or -1, which gives back
        double-shearing); required for it, refused for double-shearing.
    A : float, optional
        Rate amplitude of the RPAM field [1/s], default 0.04 pi (section 4).
    omega : float, optional
        Angular rate of the field [rad/s], 0 < omega, default 0.1 pi (section 4).
    chi : float, optional
        Angle of dilatancy [deg], 0 <= chi < phi (eqs 17b, 25b); default none (chi = 0).

    Returns
    -------
    (a, b) : (float, float)
        b = A / omega [-], the radius of the strain circle (13); a [-] the coupling:
        b h / sin(phi) (revised, from eq 30) or -b / sin(phi) (double-shearing, eq 28);
        with chi, sin(phi) becomes sin(phi - chi) / cos(chi) (:func:`sin_phi_star`).

    Notes
    -----
    With u = 2 (theta_T + omega t) and tau = 2 omega t, eqs (28) and (30) become
    du/dtau = 1 + a cos u - b cos tau and i = pi/4 - u/2 (docs/theory.md).

    Examples
    --------
    >>> [round(x, 6) for x in reduction("revised-double-shearing", phi=30, h=1)]
    [0.8, 0.4]
    """
    from .._solving.models import get_model

    spec = get_model(model)
    if spec.name not in ("double-shearing", "revised-double-shearing"):
        raise ParameterError(
            "model", model, "double-shearing or revised-double-shearing (the rate models)"
        )
    phi = V.in_range("phi", phi)
    if spec.uses_h:
        if h is None:
            raise ParameterError("h", None, f"required for model {spec.name!r}: " + V.describe("h"))
        h = V.h_value(h)
    elif h is not None:
        raise ParameterError("h", h, "only with model 'revised-double-shearing'")
    _, _, b = _field(A, omega)
    s = math.sin(math.radians(phi)) if chi is None else sin_phi_star(phi, chi)
    a = (b * h if spec.uses_h else -b) / s
    if abs(a) > A_MAX:
        raise ParameterError(
            "phi", phi, f"a = {a:.6g} within |a| <= {A_MAX:g}: raise phi (or lower h or A/omega)"
        )
    return float(a), float(b)


def h_from_a(a, *, phi, b):
    """The revised model's h for a reduced coupling a: h = a sin(phi) / b.

    Parameters
    ----------
    a : float or array_like
        Reduced coupling [-], a >= 0.
    phi : float or array_like
        Angle of internal friction [deg], 1e-6 <= phi <= 90 (broadcast with ``a``).
    b : float
        b = A / omega [-], 0 < b.

    Returns
    -------
    float or ndarray
        h [-] (the inverse of :func:`reduction` for ``revised-double-shearing``).

    Examples
    --------
    >>> round(h_from_a(0.8, phi=30, b=0.4), 12)
    1.0
    """
    b = _b_value(b)
    if b == 0.0:
        raise ParameterError("b", b, f"0 < b <= {B_MAX:g} (h = a sin(phi) / b)")
    a_arr = np.asarray(a, dtype=float)
    if not np.all(np.isfinite(a_arr)) or np.any(a_arr < 0):
        raise ParameterError("a", a, "finite and >= 0 (the revised model has h >= 0)")
    phi_arr = V.array_in_range("phi", phi)
    h = a_arr * np.sin(np.radians(phi_arr)) / b
    return float(h) if np.ndim(h) == 0 else h


# --- rotation number ---------------------------------------------------------------------
class RotationNumber(NamedTuple):
    """A rotation number and its error estimate (both dimensionless, u per tau)."""

    rho: float
    error: float


def rotation_number(a, b, *, method="monodromy", theta0=45.0, periods=400):
    """The rotation number rho = lim (u(tau) - u(0)) / tau of du/dtau = 1 + a cos u - b cos tau.

    Parameters
    ----------
    a : float
        Reduced coupling [-], ``|a|`` <= 1e4.
    b : float
        Reduced forcing b = A / omega [-], 0 <= b <= 50.
    method : {"monodromy", "birkhoff"}
        ``monodromy`` (default): from the monodromy matrix of the linear system behind the
        phase equation over one forcing period (exact but for quadrature error; the
        step count doubles until the estimate is below 1e-6).
        ``birkhoff``: integrate the phase equation from u(0) = 2 theta0 over ``periods``
        forcing periods and take the weighted Birkhoff average of the advance per period
        (Das et al. 2017); slower, an independent check.
    theta0 : float
        theta_T^0 [deg], the start of the ``birkhoff`` integration (rho does not depend
        on it; ``monodromy`` does not use it).
    periods : int
        Forcing periods of the ``birkhoff`` average, 16 to 100000.

    Returns
    -------
    RotationNumber
        ``rho`` [-] >= 0 and ``error``, an upper estimate of its error: the change from
        half the steps (monodromy) or half the periods (birkhoff: the averaging only; its
        RK4 steps, twice as many as the monodromy's first, add about 1e-8).

    Notes
    -----
    rho = 0: locked, theta_T follows theta_D and i stays bounded (the paper's "stable
    delayed"). rho > 0: slipping; theta_T turns on average at (1 - rho) times the rate
    of theta_D, and i drifts at -rho omega [rad/s]. rho = 1: the stress axes do not turn
    on average. For b = 0 and ``|a|`` < 1 (Adler's equation), rho = sqrt(1 - a^2); the sign
    is that of du/dtau at a = b = 0 (u increases), so rho >= 0 everywhere.

    Examples
    --------
    >>> round(rotation_number(0.6, 0.0).rho, 6)
    0.8
    """
    a = _a_value(a)
    b = _b_value(b)
    method = V.choice("method", method, ("monodromy", "birkhoff"))
    K = _k()
    if method == "monodromy":
        rho, err = K.rotation_number(a, b, _BASE_RHO, ROTATION_TOL)
    else:
        if isinstance(periods, bool) or not isinstance(periods, (int, np.integer)) or not (
            16 <= periods <= 100_000
        ):
            raise ParameterError("periods", periods, "a whole number, 16 <= periods <= 100000")
        n = int(K.steps_per_period(a, b, 2 * _BASE_RHO))
        rho, err = K.birkhoff_rotation_number(a, b, _u0(theta0), int(periods), n)
    return RotationNumber(float(rho), float(err))


# --- lock boundary ---------------------------------------------------------------------------
@functools.lru_cache(maxsize=4096)
def _a_c(b):
    return float(_k().lock_boundary(b, _BASE_RHO, _SCAN, 1e-10))


def lock_boundary(b):
    """The lock boundary a_c(b): the smallest ``|a|`` at which the phase locks (rho = 0).

    Parameters
    ----------
    b : float or array_like
        b = A / omega [-], 0 <= b <= 50.

    Returns
    -------
    float or ndarray
        a_c [-], to 1e-9 (bisection on the lock test to 1e-10). a_c(0) = 1; a_c <= 1 + b,
        since for ``|a|`` > 1 + b the phase is trapped. rho is even in a, so the double-shearing
        model (a < 0) locks for a <= -a_c.

    Notes
    -----
    [0, 1 + b] is scanned at 400 points for the first locked one; a locked interval
    narrower than (1 + b)/400 below it would be missed (none is known for b <= 50).

    Examples
    --------
    >>> round(lock_boundary(0.0), 6)
    1.0
    """
    b_arr = np.asarray(b, dtype=object)
    vals = np.array([_a_c(_b_value(x)) for x in b_arr.ravel()], dtype=float)
    return float(vals[0]) if b_arr.ndim == 0 else vals.reshape(b_arr.shape)


# --- mean deviation over the window -----------------------------------------------------------
def mean_i_ab(a, b, *, theta0=45.0, window=LOCK_WINDOW):
    """The deviation i averaged over a window of rotation, as a function of (a, b).

    Parameters
    ----------
    a : float or array_like
        Reduced coupling [-], ``|a|`` <= 1e4.
    b : float or array_like
        b = A / omega [-], 0 <= b <= 50 (broadcast with ``a``).
    theta0 : float
        theta_T^0 [deg], default 45 (section 4.6).
    window : (float, float)
        Rotation ``|theta_D - theta_D^0|`` [deg] over which i is averaged; default 120 to 720
        (section 4.6, Fig 6), i.e. tau from 4 pi / 3 to 8 pi.

    Returns
    -------
    float or ndarray
        Mean i [deg] (time average, i continuous from i(0) = 45 - theta0). Meaningful as a
        steady deviation where the phase is locked; where it slips, i drifts and the mean
        depends on the window.

    Notes
    -----
    i = pi/4 - u/2 with u from du/dtau = 1 + a cos u - b cos tau, u(0) = 2 theta0,
    integrated by RK4 (through the linear system behind the phase equation) with the step
    halved until the change is below 1e-5 deg. Equal to :func:`rpam.window_mean_i` of the
    solution of any (phi, h, A, omega) with these (a, b).

    Examples
    --------
    >>> round(mean_i_ab(2.0, 0.0, window=(3600, 7200)), 4)   # b = 0: cos u* = -1/a
    -15.0
    """
    af, bf, shape = _ab_arrays(a, b)
    tau1, tau2 = _tau_window(window)
    mu, _ = _k().points_kernel(af, bf, _u0(theta0), tau1, tau2, _BASE_MEAN, _tol_u(MEAN_TOL))
    return _out(np.degrees(0.25 * math.pi - 0.5 * mu), shape)


def a_for_mean_i(i_target, b, *, theta0=45.0, window=LOCK_WINDOW):
    """The coupling a >= a_c(b) (locked, revised side) whose mean i over the window is ``i_target``.

    Parameters
    ----------
    i_target : float
        Target mean deviation [deg], between the mean at a = a_c(b) and 0.
    b : float
        b = A / omega [-], 0 <= b <= 50.
    theta0, window
        As in :func:`mean_i_ab`.

    Returns
    -------
    float
        a [-], to 1e-12 relative (Brent's method on :func:`mean_i_ab`, which rises with a
        on the locked side). With it h = a sin(phi) / b for every phi (:func:`h_from_a`).

    Examples
    --------
    >>> a = a_for_mean_i(-20.0, 0.4)
    >>> round(float(mean_i_ab(a, 0.4)), 9)
    -20.0
    """
    from scipy.optimize import brentq

    i_target = V.real_scalar("i_target", i_target)
    b = _b_value(b)
    lo = lock_boundary(b)

    def g(a):
        return mean_i_ab(a, b, theta0=theta0, window=window) - i_target

    g_lo = g(lo)
    hi = max(2.0 * lo, 1.0)
    g_hi = g(hi)
    while g_hi < 0.0 and hi < A_MAX / 2:
        hi *= 2.0
        g_hi = g(hi)
    if not (g_lo <= 0.0 <= g_hi):
        raise ParameterError(
            "i_target", i_target,
            f"a locked mean i between {g_lo + i_target:.6g} (at a = a_c = {lo:.6g}) and "
            f"{g_hi + i_target:.6g} [deg] for b = {b:g}",
        )
    return float(brentq(g, lo, hi, xtol=1e-13, rtol=1e-13))


def h_for_mean_i(i_target, *, phi, A=None, omega=None, theta0=45.0, window=LOCK_WINDOW):
    """Calibrate the revised model's h to a target mean i for every phi with one root in a.

    Parameters
    ----------
    i_target : float
        Target mean i [deg] over the window (section 4.6: the averaged i of Fig 6).
    phi : float or array_like
        Angle(s) of internal friction [deg].
    A, omega : float, optional
        The field [1/s], [rad/s]; defaults of section 4.
    theta0, window
        As in :func:`mean_i_ab` (defaults: 45 deg, 120 to 720 deg).

    Returns
    -------
    float or ndarray
        h [-] = a sin(phi) / b with a = :func:`a_for_mean_i` (i_target, b): h / sin(phi) is
        the same for every phi (Fig 6).

    Examples
    --------
    >>> h = h_for_mean_i(-20.0, phi=[20.0, 40.0])
    >>> round(float(h[1] / h[0]), 6) == round(math.sin(math.radians(40)) / math.sin(math.radians(20)), 6)
    True
    """
    _, _, b = _field(A, omega)
    a = a_for_mean_i(i_target, b, theta0=theta0, window=window)
    return h_from_a(a, phi=phi, b=b)


# --- the map -----------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class LockMap:
    """Rotation number and mean deviation over a grid of (a, b).

    Attributes
    ----------
    a : ndarray, shape (n_a,)
        Reduced coupling [-] (columns).
    b : ndarray, shape (n_b,)
        b = A / omega [-] (rows).
    rho, rho_err : ndarray, shape (n_b, n_a)
        Rotation number [-] and its error estimate (:func:`rotation_number`).
    mean_i : ndarray, shape (n_b, n_a)
        i [deg] averaged over ``window`` from theta_T^0 = ``theta0`` (:func:`mean_i_ab`),
        at every cell; a steady deviation only where ``locked``.
    mean_i_err : ndarray, shape (n_b, n_a)
        Its error estimate [deg] (change from half the steps; <= 1e-3, the error itself
        about 15 times smaller).
    locked : ndarray of bool, shape (n_b, n_a)
        rho == 0.
    a_c : ndarray, shape (n_b,)
        The lock boundary a_c(b) of each row (:func:`lock_boundary`).
    theta0 : float
        theta_T^0 [deg] of ``mean_i``.
    window : (float, float)
        Rotation window [deg] of ``mean_i``.

    Arrays are read-only; ``rho[j, k]`` is the cell (a[k], b[j]).
    """

    a: np.ndarray
    b: np.ndarray
    rho: np.ndarray
    rho_err: np.ndarray
    mean_i: np.ndarray
    mean_i_err: np.ndarray
    locked: np.ndarray
    a_c: np.ndarray
    theta0: float
    window: tuple

    def _repr_html_(self):
        from .._solving.interop import lockmap_html

        return lockmap_html(self)

    @property
    def shape(self):
        """(n_b, n_a)."""
        return self.rho.shape

    @property
    def mean_i_locked(self):
        """``mean_i`` with NaN in the slipping cells (for contours of the locked region)."""
        out = np.where(self.locked, self.mean_i, np.nan)
        out.setflags(write=False)
        return out

    def cell(self, a, b):
        """(rho, mean_i [deg], locked) of the grid cell nearest to (a, b) (for hover readouts)."""
        k = int(np.abs(self.a - float(a)).argmin())
        j = int(np.abs(self.b - float(b)).argmin())
        return float(self.rho[j, k]), float(self.mean_i[j, k]), bool(self.locked[j, k])

    def to_csv(self, path=None):
        """The map as CSV, one row per cell: a,b,rho,rho_err,mean_i_deg,mean_i_err_deg,locked.

        Metadata lines start with '#'. Returns the text; with ``path`` also writes it
        (atomically).
        """
        from .. import __version__

        lines = [
            f"# rpam {__version__} lock map: du/dtau = 1 + a cos u - b cos tau "
            "(docs/theory.md)",
            f"# n_a = {self.a.size}, n_b = {self.b.size}, theta0_deg = {self.theta0!r}, "
            f"window_deg = {self.window[0]!r} {self.window[1]!r}",
            "a,b,rho,rho_err,mean_i_deg,mean_i_err_deg,locked",
        ]
        a, rho, err, mi, mie, lk = (x.tolist() for x in (self.a, self.rho, self.rho_err,
                                                          self.mean_i, self.mean_i_err, self.locked))
        for j, bj in enumerate(self.b.tolist()):
            for k, ak in enumerate(a):
                lines.append(
                    f"{ak!r},{bj!r},{rho[j][k]!r},{err[j][k]:.3g},{mi[j][k]!r},{mie[j][k]:.3g},"
                    f"{int(lk[j][k])}"
                )
        text = "\n".join(lines) + "\n"
        if path is not None:
            from .._solving.result import write_text_atomic

            write_text_atomic(path, text)
        return text


def _range_value(name, rng, lo_bound, hi_bound):
    try:
        lo, hi = (V.real_scalar(name, x) for x in rng)
    except ParameterError:
        raise
    except (TypeError, ValueError):
        raise ParameterError(name, rng, "two numbers LO < HI") from None
    if not (lo_bound <= lo < hi <= hi_bound):
        raise ParameterError(name, rng, f"{lo_bound:g} <= LO < HI <= {hi_bound:g}")
    return lo, hi


def _n_value(n):
    ns = (n, n) if np.ndim(n) == 0 else tuple(n)
    if len(ns) != 2:
        raise ParameterError("n", n, "a whole number, or two (n_a, n_b)")
    out = []
    for x in ns:
        if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or not 2 <= x <= MAP_N_MAX:
            raise ParameterError("n", n, f"whole numbers 2 <= n <= {MAP_N_MAX}")
        out.append(int(x))
    return tuple(out)


def lock_map(a_range=(-4.0, 4.0), b_range=(0.0, 2.0), n=201, *, theta0=45.0, window=LOCK_WINDOW):
    """The lock map over a grid of (a, b), computed once per process for each grid.

    Parameters
    ----------
    a_range : (float, float)
        LO < HI of a [-], within -100 ... 100.
    b_range : (float, float)
        LO < HI of b = A / omega [-], within 0 ... 50.
    n : int or (int, int)
        Grid points per axis, or (n_a, n_b); 2 to 2000 each.
    theta0 : float
        theta_T^0 [deg] of the mean i, default 45.
    window : (float, float)
        Rotation window [deg] of the mean i, default 120 to 720 (section 4.6).

    Returns
    -------
    LockMap
        Immutable; the same object for the same arguments (cached, 8 grids).

    Notes
    -----
    Compiled and parallel over cells: a 400 x 400 grid over a in [-3, 3], b in [0, 2]
    takes a few seconds on two cores (benchmarks/lockmap.py).

    Examples
    --------
    >>> m = lock_map((0.0, 2.0), (0.0, 0.4), n=(5, 2))
    >>> m.locked[0].tolist()     # b = 0: locked for a >= 1
    [False, False, True, True, True]
    """
    a_range = _range_value("a_range", a_range, -MAP_A_MAX, MAP_A_MAX)
    b_range = _range_value("b_range", b_range, 0.0, B_MAX)
    n = _n_value(n)
    theta0 = V.in_range("theta0", theta0)
    window = _window_value(window)
    return _lock_map_cached(a_range, b_range, n, theta0, window)


@functools.lru_cache(maxsize=8)
def _lock_map_cached(a_range, b_range, n, theta0, window):
    K = _k()
    a = np.linspace(a_range[0], a_range[1], n[0])
    b = np.linspace(b_range[0], b_range[1], n[1])
    tau1, tau2 = _tau_window(window)
    rho, err, mu, mu_err = K.map_kernel(a, b, _u0(theta0), tau1, tau2, _BASE_RHO, ROTATION_TOL,
                                        _BASE_MEAN, _tol_u(MAP_MEAN_TOL))
    a_c = K.boundary_kernel(b, _BASE_RHO, _SCAN, 1e-10)
    return LockMap(
        a=read_only(a), b=read_only(b), rho=read_only(rho), rho_err=read_only(err),
        mean_i=read_only(np.degrees(0.25 * math.pi - 0.5 * mu)),
        mean_i_err=read_only(np.degrees(0.5 * mu_err)),
        locked=read_only(rho == 0.0),
        a_c=read_only(a_c), theta0=theta0, window=window,
    )


def default_lock_map():
    """The explorer's map: a in [-4, 4], b in [0, 2], 201 x 201, theta_T^0 = 45 deg, window
    120-720 deg; computed at the first call (about a second) and cached for the process."""
    return lock_map()


# --- where a parameter set sits ------------------------------------------------------------
@dataclass(frozen=True)
class LockPoint:
    """Where one model's parameters sit on the lock map.

    Attributes
    ----------
    model : str
    phi, h, A, omega : float or None
        The inputs [deg], [-], [1/s], [rad/s] (defaults filled in).
    a, b : float
        Reduced numbers [-] (:func:`reduction`).
    rho, rho_err : float
        Rotation number and its error estimate [-].
    a_c : float
        Lock boundary a_c(b) [-]; locked when ``|a|`` >= a_c.
    locked : bool
        rho == 0.
    mean_i : float
        i [deg] averaged over ``window`` from theta_T^0 = ``theta0``.
    theta0 : float
    window : (float, float)
    chi : float or None
        Angle of dilatancy [deg] (None: incompressible).
    """

    model: str
    phi: float
    h: float | None
    A: float
    omega: float
    a: float
    b: float
    rho: float
    rho_err: float
    a_c: float
    locked: bool
    mean_i: float
    theta0: float
    window: tuple
    chi: float | None = None

    @property
    def state(self):
        """``"locked"`` or ``"slipping"``."""
        return "locked" if self.locked else "slipping"


def where(model, *, phi, h=None, A=None, omega=None, theta0=45.0, window=LOCK_WINDOW, chi=None):
    """Where a model and its parameters sit on the lock map: (a, b), rho, locked, mean i.

    Parameters
    ----------
    model : {"double-shearing", "revised-double-shearing"}
    phi : float
        Angle of internal friction [deg].
    h : float, optional
        Revised model's parameter [-] (required for it).
    A, omega : float, optional
        The field [1/s], [rad/s], defaults 0.04 pi and 0.1 pi (section 4).
    theta0 : float
        theta_T^0 [deg] of the mean i, default 45.
    window : (float, float)
        Rotation window [deg] of the mean i, default 120 to 720.
    chi : float, optional
        Angle of dilatancy [deg], 0 <= chi < phi: it enters through a only
        (:func:`reduction`); the map itself, in (a, b), is the same for every chi.

    Returns
    -------
    LockPoint
        Costs well under a millisecond once compiled (a_c is cached per b), so it can run
        on every slider move.

    Examples
    --------
    >>> where("revised-double-shearing", phi=35, h=1.5).state
    'locked'
    >>> where("double-shearing", phi=22.7).state
    'slipping'
    """
    from .._solving.models import get_model

    a, b = reduction(model, phi=phi, h=h, A=A, omega=omega, chi=chi)
    A, omega, _ = _field(A, omega)
    theta0 = V.in_range("theta0", theta0)
    window = _window_value(window)
    tau1, tau2 = _tau_window(window)
    K = _k()
    rho, err = K.rotation_number(a, b, _BASE_RHO, ROTATION_TOL)
    mu, _ = K.window_mean_u_linear(a, b, _u0(theta0), tau1, tau2, _BASE_MEAN, _tol_u(MEAN_TOL))
    spec = get_model(model)
    return LockPoint(
        model=spec.name, phi=float(phi), h=None if h is None else float(h),
        A=A, omega=omega,
        a=a, b=b, rho=float(rho), rho_err=float(err), a_c=lock_boundary(b),
        locked=bool(rho == 0.0), mean_i=math.degrees(0.25 * math.pi - 0.5 * mu),
        theta0=theta0, window=window, chi=None if chi is None else float(chi),
    )
