"""Calibration of h in the revised double-shearing model from (phi, averaged i), section 4.6.

For a given phi the averaged deviation i (over 120-720 deg of rotation, theta_T^0 = 45 deg)
rises monotonically towards 0 as h grows, but only on the locked branch (h above the lock
threshold, about 1.49 at phi = 35 deg).  Below it the response slips and its "average"
is no property of the material.  The calibration therefore (1) solves a coarse h grid for
every phi in one batch, (2) finds the locked branch with :func:`rpam.classify`, (3) solves
mean_i(h) = target, target - tol, target + tol on that branch by a vectorised safeguarded
regula falsi (Illinois), every unresolved root advancing in one batch solve per iteration.

Degrees at the boundary.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass

import numpy as np

from .measures import _window, classify, window_batch, window_mean_i
from .._solving.validate import ParameterError, array_in_range, real_scalar

__all__ = ["calibrate_h", "calibrate_grid", "Calibration", "CalibrationGrid", "fig6_curves",
           "CalibrationCurves"]

MODEL = "revised-double-shearing"

#: Default search range of h [-] and the coarse grid's size.
H_RANGE = (0.05, 100.0)
N_GRID = 32
#: Above this h the coarse grid is solved only where needed (large h is the costly part).
H_SPLIT = 20.0
#: Probes per bracket and solve when refining the lock threshold.
LOCK_PROBES = 7
#: A root is accepted when the averaged i is this close to its level [deg].
F_TOL = 1e-6
MAX_ITER = 40


@dataclass(frozen=True)
class Calibration:
    """The h that gives a target averaged i for one phi, and its +/- tol interval.

    Attributes
    ----------
    h : float
        h [-] at which the averaged i equals ``i_target``.
    h_low, h_high : float
        The h range [-] keeping the averaged i within i_target -/+ tol: h_low gives
        i_target - tol (or is the lock threshold ``h_lock`` when that level lies below the
        locked range), h_high gives i_target + tol (``inf`` when i_target + tol >= 0 or lies
        beyond ``h_range``: every larger h stays within the tolerance).
    phi : float
        Angle of internal friction [deg].
    i_target, tol : float
        Target averaged i and its tolerance [deg].
    i_at_h : float
        The averaged i [deg] computed at ``h`` (equals i_target to F_TOL).
    h_lock : float
        Smallest h [-] found locked (to 0.1 %) within ``h_range``; nan if every h of the
        range is locked.
    i_lock : float
        Averaged i [deg] at ``h_lock``: the most negative target the locked branch reaches.
    theta0, A, omega, window
        The settings: theta_T^0 [deg], A [1/s], omega [rad/s], window of rotation [deg].
    """

    h: float
    h_low: float
    h_high: float
    phi: float
    i_target: float
    tol: float
    i_at_h: float
    h_lock: float
    i_lock: float
    theta0: float
    A: float
    omega: float
    window: tuple

    @property
    def interval(self) -> tuple[float, float]:
        """(h_low, h_high) [-]: the h keeping the averaged i within +/- tol."""
        return (self.h_low, self.h_high)

    def as_dict(self) -> dict:
        """Plain numbers (inf as the string "inf"), for JSON."""
        def num(x):
            x = float(x)
            if math.isinf(x):
                return "inf" if x > 0 else "-inf"
            return None if math.isnan(x) else x

        return {
            "h": num(self.h), "interval": [num(self.h_low), num(self.h_high)],
            "phi_deg": num(self.phi), "i_target_deg": num(self.i_target), "tol_deg": num(self.tol),
            "i_at_h_deg": num(self.i_at_h), "h_lock": num(self.h_lock),
            "i_lock_deg": num(self.i_lock), "theta0_deg": num(self.theta0),
            "A_per_s": num(self.A), "omega_rad_per_s": num(self.omega),
            "window_deg": [num(w) for w in self.window],
        }


@dataclass(frozen=True, eq=False)
class CalibrationGrid:
    """Calibrations over phi x i_target (Fig 6); nan where no h reaches the target.

    Attributes
    ----------
    phi : ndarray, shape (n_phi,)
        [deg]
    i_target : ndarray, shape (n_i,)
        [deg]
    h, h_low, h_high, i_at_h : ndarray, shape (n_phi, n_i)
        As in :class:`Calibration` (nan where unreachable).
    reason : ndarray of str, shape (n_phi, n_i)
        "" where calibrated, else why not.
    h_lock, i_lock : ndarray, shape (n_phi,)
        The lock threshold of h and the averaged i there, per phi.
    tol : float
    settings : dict
        theta0 [deg], A [1/s], omega [rad/s], window [deg], h_range.
    elapsed_s : float
        Wall time of the calibration [s].
    n_solves : int
        Trajectories integrated.
    """

    phi: np.ndarray
    i_target: np.ndarray
    h: np.ndarray
    h_low: np.ndarray
    h_high: np.ndarray
    i_at_h: np.ndarray
    reason: np.ndarray
    h_lock: np.ndarray
    i_lock: np.ndarray
    tol: float
    settings: dict
    elapsed_s: float
    n_solves: int

    def calibration(self, k: int, j: int) -> Calibration:
        """Cell (phi[k], i_target[j]) as a :class:`Calibration`; ParameterError if unreachable."""
        if self.reason[k, j]:
            raise ParameterError("i_target", float(self.i_target[j]), self.reason[k, j])
        s = self.settings
        return Calibration(
            h=float(self.h[k, j]), h_low=float(self.h_low[k, j]), h_high=float(self.h_high[k, j]),
            phi=float(self.phi[k]), i_target=float(self.i_target[j]), tol=self.tol,
            i_at_h=float(self.i_at_h[k, j]), h_lock=float(self.h_lock[k]),
            i_lock=float(self.i_lock[k]), theta0=s["theta0"], A=s["A"], omega=s["omega"],
            window=tuple(s["window"]),
        )

    def to_csv(self, path=None) -> str:
        """One row per (phi, i_target): phi_deg,i_target_deg,tol_deg,h,h_low,h_high,i_at_h_deg,
        h_lock,i_lock_deg (empty where unreachable, ``inf`` for an open interval); '#' metadata
        lines first, with one ``# unreachable:`` line per empty cell giving the reason.
        :func:`rpam.read_csv` reads it back."""
        from .._solving.result import write_text_atomic
        from .. import __version__

        s = self.settings
        lines = [
            f"# rpam: {__version__}",
            f"# model: {MODEL}",
            f"# theta0_deg: {s['theta0']!r}",
            f"# A_per_s: {s['A']!r}",
            f"# omega_rad_per_s: {s['omega']!r}",
            f"# window_deg: {s['window'][0]!r} {s['window'][1]!r}",
            f"# h_range: {s['h_range'][0]!r} {s['h_range'][1]!r}",
            f"# tol_deg: {self.tol!r}",
        ]
        for k, p in enumerate(self.phi):
            for j, it in enumerate(self.i_target):
                if self.reason[k, j]:
                    lines.append(f"# unreachable: phi_deg={float(p)!r} i_target_deg={float(it)!r}: "
                                 f"{self.reason[k, j]}")
        lines.append("phi_deg,i_target_deg,tol_deg,h,h_low,h_high,i_at_h_deg,h_lock,i_lock_deg")

        def f(x):
            return "" if not np.isfinite(x) and np.isnan(x) else repr(float(x))

        for k, p in enumerate(self.phi):
            for j, it in enumerate(self.i_target):
                lines.append(",".join([
                    repr(float(p)), repr(float(it)), repr(self.tol), f(self.h[k, j]),
                    f(self.h_low[k, j]), f(self.h_high[k, j]), f(self.i_at_h[k, j]),
                    f(self.h_lock[k]), f(self.i_lock[k]),
                ]))
        text = "\n".join(lines) + "\n"
        if path is not None:
            write_text_atomic(path, text)
        return text


class _Evaluator:
    """Averaged i and lock state for arrays of (phi, h), one batch solve per call."""

    def __init__(self, theta0, A, omega, window):
        self.kw = dict(theta0=theta0, A=A, omega=omega, window=window)
        self.window = window
        self.n_solves = 0

    def __call__(self, phi, h):
        phi = np.asarray(phi, float).ravel()
        h = np.asarray(h, float).ravel()
        if phi.size == 0:
            return np.empty(0), np.empty(0, bool)
        batch = window_batch(MODEL, phi=phi, h=h, **self.kw)
        self.n_solves += phi.size
        mean = np.array([window_mean_i(r, self.window) for r in batch])
        locked = np.array([classify(r, transient_deg=self.window[0]).locked for r in batch])
        return mean, locked


def _illinois(ev, phi, y, xa, xb, fa, fb, x0):
    """Vectorised regula falsi (Illinois) in x = log h for ev(phi, e^x) - y = 0.

    f(xa) < 0 < f(xb) for each root; x0 is a first guess inside the bracket.
    Returns (x, f(x) + y).
    """
    n = y.size
    x = x0.copy()
    fx = np.full(n, np.nan)
    done = np.zeros(n, bool)
    last = np.zeros(n, int)  # which end was replaced last: -1 a, +1 b
    for _ in range(MAX_ITER):
        act = ~done
        if not act.any():
            break
        m, _ = ev(phi[act], np.exp(x[act]))
        f = m - y[act]
        idx = np.flatnonzero(act)
        fx[idx] = f
        conv = (np.abs(f) < F_TOL) | (xb[idx] - xa[idx] < 1e-13)
        done[idx[conv]] = True
        for k, fk in zip(idx[~conv], f[~conv]):
            if fk < 0:
                xa[k], fa[k] = x[k], fk
                if last[k] == -1:
                    fb[k] *= 0.5
                last[k] = -1
            else:
                xb[k], fb[k] = x[k], fk
                if last[k] == 1:
                    fa[k] *= 0.5
                last[k] = 1
            x[k] = (xa[k] * fb[k] - xb[k] * fa[k]) / (fb[k] - fa[k])
    return x, fx + y


def calibrate_grid(
    phis,
    i_targets,
    tol=1.0,
    *,
    theta0=45.0,
    A=None,
    omega=None,
    window=(120.0, 720.0),
    h_range=H_RANGE,
    n_grid=N_GRID,
):
    """Calibrate h for every (phi, i_target) pair: Fig 6 of the paper.

    Parameters
    ----------
    phis : array_like
        Angles of internal friction [deg], 1e-6 <= phi <= 90.
    i_targets : array_like
        Target averaged deviations [deg], each < 0.
    tol : float
        Tolerance on the averaged i [deg], > 0 (the paper's +/- 1 deg).
    theta0 : float
        theta_T^0 [deg], default 45 (section 4.6).
    A, omega : float, optional
        The field [1/s], [rad/s]; defaults 0.04 pi, 0.1 pi.
    window : (float, float)
        Rotation [deg] averaged over, default (120, 720).
    h_range : (float, float)
        Range of h [-] searched, default (0.05, 100).
    n_grid : int
        Size of the coarse geometric h grid per phi (default 32).

    Returns
    -------
    CalibrationGrid
        Cells that no h in ``h_range`` reaches are nan, with the reason.

    Notes
    -----
    Eq (30) holds h and phi only as h / sin(phi), so for fixed A, omega, theta_T^0 and window
    each target fixes h / sin(phi): the calibrated h is proportional to sin(phi) (computed here
    for each phi independently; the proportionality is a check, see docs/theory.md).

    Examples
    --------
    >>> g = calibrate_grid([30, 40], [-20])
    >>> bool(g.h[1, 0] > g.h[0, 0])
    True
    """
    t_start = time.perf_counter()
    phis = np.atleast_1d(array_in_range("phi", phis)).astype(float).ravel()
    tg = np.atleast_1d(np.asarray(i_targets, dtype=object)).ravel()
    targets = np.array([real_scalar("i_target", v) for v in tg], float)
    tol = real_scalar("tol", tol)
    if not tol > 0:
        raise ParameterError("tol", tol, "tol > 0 [deg]")
    lo_w, hi_w = _window(window)
    theta0 = real_scalar("theta0", theta0)
    h_min, h_max = (real_scalar("h_range", v) for v in h_range)
    if not 0 < h_min < h_max <= 1000:
        raise ParameterError("h_range", h_range, "0 < low < high <= 1000")
    n_grid = int(n_grid)
    if n_grid < 4:
        raise ParameterError("n_grid", n_grid, "n_grid >= 4")
    from .._solving.solve import DEFAULTS

    A_v = DEFAULTS["A"] if A is None else real_scalar("A", A)
    om_v = DEFAULTS["omega"] if omega is None else real_scalar("omega", omega)
    ev = _Evaluator(theta0, A_v, om_v, (lo_w, hi_w))
    n_phi, n_t = phis.size, targets.size

    # 1. coarse geometric grid of h for every phi, in one batch.  Large h costs most (the
    #    relaxation rate grows as h / sin phi), so the grid above H_SPLIT is solved only for
    #    the phi that need it (a level above the averaged i at H_SPLIT, or no lock below it).
    levels = np.stack([targets - tol, targets, targets + tol], axis=-1)  # (n_t, 3)
    if h_max > H_SPLIT * 1.5 and h_min < H_SPLIT:
        n1 = max(4, int(round(n_grid * math.log(H_SPLIT / h_min) / math.log(h_max / h_min))))
        hg = np.concatenate([np.geomspace(h_min, H_SPLIT, n1),
                             np.geomspace(H_SPLIT, h_max, max(n_grid - n1 + 1, 3))[1:]])
    else:
        n1 = n_grid
        hg = np.geomspace(h_min, h_max, n_grid)
    n_all = hg.size
    mg = np.full((n_phi, n_all), np.nan)
    lg = np.ones((n_phi, n_all), bool)
    P, H = np.meshgrid(phis, hg[:n1], indexing="ij")
    m_flat, l_flat = ev(P, H)
    mg[:, :n1] = m_flat.reshape(n_phi, n1)
    lg[:, :n1] = l_flat.reshape(n_phi, n1)
    n_eval = np.full(n_phi, n1)
    if n_all > n1:
        more = np.flatnonzero(~lg[:, n1 - 1] | (levels.max() >= mg[:, n1 - 1]))
        if more.size:
            P, H = np.meshgrid(phis[more], hg[n1:], indexing="ij")
            m_flat, l_flat = ev(P, H)
            mg[more, n1:] = m_flat.reshape(more.size, n_all - n1)
            lg[more, n1:] = l_flat.reshape(more.size, n_all - n1)
            n_eval[more] = n_all

    # 2. the locked branch: grid points above the last slipping one
    j0 = np.zeros(n_phi, int)
    for k in range(n_phi):
        slip = np.flatnonzero(~lg[k, :n_eval[k]])
        j0[k] = slip[-1] + 1 if slip.size else 0
    has_branch = j0 < n_eval
    # refine the lock threshold between grid points j0-1 (slipping) and j0 (locked):
    # LOCK_PROBES interior points per bracket and solve, shrinking it LOCK_PROBES + 1 times
    h_lock = np.full(n_phi, np.nan)
    i_lock = np.full(n_phi, np.nan)
    need = np.flatnonzero(has_branch & (j0 > 0))
    a = np.log(hg[np.maximum(j0[need] - 1, 0)])
    b = np.log(hg[j0[need]]) if need.size else np.empty(0)
    mb = mg[need, j0[need]] if need.size else np.empty(0)
    frac = np.arange(1, LOCK_PROBES + 1) / (LOCK_PROBES + 1)
    while need.size and (b - a).max() > math.log(1.001):
        x = a[:, None] + (b - a)[:, None] * frac[None, :]
        m, lk = ev(np.repeat(phis[need], LOCK_PROBES), np.exp(x).ravel())
        m, lk = m.reshape(x.shape), lk.reshape(x.shape)
        for r in range(need.size):
            q = np.flatnonzero(lk[r])
            if q.size:  # the first locked probe (locking is monotone in h)
                b_new, mb[r] = x[r, q[0]], m[r, q[0]]
                a[r] = x[r, q[0] - 1] if q[0] > 0 else a[r]
                b[r] = b_new
            else:
                a[r] = x[r, -1]
    h_lock[need] = np.exp(b)
    i_lock[need] = mb
    full = np.flatnonzero(has_branch & (j0 == 0))
    i_lock[full] = mg[full, 0]  # the whole range locks: the branch starts at h_min

    # 3. roots of mean_i(h) = level on the branch, for levels target - tol, target, target + tol
    root = np.full((n_phi, n_t, 3), np.nan)
    mval = np.full((n_phi, n_t, 3), np.nan)
    status = np.zeros((n_phi, n_t, 3), int)  # 0 root, 1 below branch, 2 above range, 3 no branch
    jobs = []  # (k, j, s, xa, xb, fa, fb, x0, y)
    for k in range(n_phi):
        if not has_branch[k]:
            status[k] = 3
            continue
        xs = np.log(hg[j0[k]:n_eval[k]])
        ms = mg[k, j0[k]:n_eval[k]]
        if j0[k] > 0:  # start the branch at the refined threshold
            xs = np.concatenate([[math.log(h_lock[k])], xs])
            ms = np.concatenate([[i_lock[k]], ms])
        ms_mono = np.maximum.accumulate(ms)  # guards a non-monotone wiggle of the coarse grid
        for j in range(n_t):
            for s in range(3):
                y = levels[j, s]
                if y < ms[0]:
                    status[k, j, s] = 1
                    continue
                if y >= ms_mono[-1]:
                    status[k, j, s] = 2
                    continue
                q = int(np.searchsorted(ms_mono, y, side="right"))  # ms[q-1] <= y < ms[q]
                q = min(max(q, 1), xs.size - 1)
                xa, xb, fa, fb = xs[q - 1], xs[q], ms[q - 1] - y, ms[q] - y
                if fa == 0:
                    root[k, j, s], mval[k, j, s] = math.exp(xa), y
                    continue
                x0 = xa + (xb - xa) * (-fa) / (fb - fa)
                jobs.append((k, j, s, xa, xb, fa, fb, x0, y))
    if jobs:
        J = np.array([jb[:3] for jb in jobs], int)
        cols = np.array([jb[3:] for jb in jobs], float)
        x, m = _illinois(
            ev, phis[J[:, 0]], cols[:, 5], cols[:, 0].copy(), cols[:, 1].copy(),
            cols[:, 2].copy(), cols[:, 3].copy(), cols[:, 4].copy(),
        )
        root[J[:, 0], J[:, 1], J[:, 2]] = np.exp(x)
        mval[J[:, 0], J[:, 1], J[:, 2]] = m

    # 4. assemble, with reasons where the centre level is unreachable
    h = root[..., 1].copy()
    i_at = mval[..., 1].copy()
    h_low = np.where(status[..., 0] == 1, h_lock[:, None], root[..., 0])
    h_low = np.where(np.isnan(h_low) & (status[..., 0] == 1), h_min, h_low)
    h_high = np.where(status[..., 2] == 2, math.inf, root[..., 2])
    reason = np.full((n_phi, n_t), "", dtype=object)
    for k in range(n_phi):
        for j in range(n_t):
            st, y = status[k, j, 1], targets[j]
            if st == 0:
                continue
            if y >= 0:
                why = ("an averaged i < 0 deg: the locked revised model lags, -45 < i < 0, "
                       "and i -> 0 only as h -> infinity")
            elif st == 1:
                why = (f"an averaged i >= {i_lock[k]:.4g} deg at phi = {phis[k]:g} deg: below it "
                       f"the response slips (h < {h_lock[k]:.4g}) and no h locks at that i")
            elif st == 2:
                why = (f"an averaged i < {mg[k, n_eval[k] - 1]:.4g} deg at phi = {phis[k]:g} deg, reached by "
                       f"h <= {h_max:g} (widen h_range)")
            else:
                why = f"a phi at which some h in [{h_min:g}, {h_max:g}] locks (none does)"
            reason[k, j] = why
            h[k, j] = h_low[k, j] = h_high[k, j] = i_at[k, j] = np.nan
    return CalibrationGrid(
        phi=phis, i_target=targets, h=h, h_low=h_low, h_high=h_high, i_at_h=i_at,
        reason=reason.astype(str), h_lock=h_lock, i_lock=i_lock, tol=tol,
        settings={"theta0": theta0, "A": A_v, "omega": om_v, "window": (lo_w, hi_w),
                  "h_range": (h_min, h_max)},
        elapsed_s=time.perf_counter() - t_start, n_solves=ev.n_solves,
    )


def calibrate_h(
    phi,
    i_target,
    tol=1.0,
    *,
    theta0=45.0,
    A=None,
    omega=None,
    window=(120.0, 720.0),
    h_range=H_RANGE,
):
    """The h of the revised double-shearing model that gives an averaged i, section 4.6.

    Parameters
    ----------
    phi : float
        Angle of internal friction [deg], 1e-6 <= phi <= 90.
    i_target : float
        Measured (target) averaged deviation i [deg], < 0.
    tol : float
        Tolerance on i [deg], default 1 (the paper's +/- 1 deg).
    theta0 : float
        theta_T^0 [deg], default 45.
    A, omega : float, optional
        The field [1/s], [rad/s]; defaults 0.04 pi, 0.1 pi.
    window : (float, float)
        Rotation ``|theta_D - theta_D^0|`` [deg] averaged over, default (120, 720).
    h_range : (float, float)
        Range of h [-] searched, default (0.05, 100).

    Returns
    -------
    Calibration
        ``h``, the interval ``(h_low, h_high)`` keeping i within +/- tol, and the lock
        threshold of the range.

    Raises
    ------
    ParameterError
        When no h reaches the target: i_target >= 0, below the locked range (the response
        slips before it locks at that i), or needing h beyond ``h_range``.

    Examples
    --------
    >>> c = calibrate_h(35, -25)
    >>> round(c.h, 3), tuple(round(x, 3) for x in c.interval)
    (1.928, (1.877, 1.984))
    """
    phi = real_scalar("phi", phi)
    i_target = real_scalar("i_target", i_target)
    grid = calibrate_grid(
        [phi], [i_target], tol, theta0=theta0, A=A, omega=omega, window=window, h_range=h_range,
    )
    return grid.calibration(0, 0)


# --- Fig 6's curves ------------------------------------------------------------------------
#: phi [deg] of the one calibration per target that :func:`fig6_curves` scales.
FIG6_PHI_REF = 30.0


@dataclass(frozen=True, eq=False)
class CalibrationCurves:
    """h against phi for each averaged i (Fig 6), from :func:`fig6_curves`.

    Attributes
    ----------
    phi : ndarray, shape (n_phi,)
        [deg]
    i_target : ndarray, shape (n_i,)
        The averaged i of each curve [deg].
    h, h_low, h_high : ndarray, shape (n_i, n_phi)
        The calibrated h [-] and the interval keeping i within +/- ``tol`` (nan where the
        target is unreachable).
    h_over_sin_phi : ndarray, shape (n_i,)
        The constant h / sin(phi) of each curve [-].
    reason : tuple of str
        "" per curve where calibrated, else why not (at :data:`FIG6_PHI_REF`).
    tol : float
        [deg]
    settings : dict
        theta0 [deg], A [1/s], omega [rad/s], window [deg], phi_ref [deg].
    """

    phi: np.ndarray
    i_target: np.ndarray
    h: np.ndarray
    h_low: np.ndarray
    h_high: np.ndarray
    h_over_sin_phi: np.ndarray
    reason: tuple
    tol: float
    settings: dict


def fig6_curves(i_targets=None, *, phi=None, tol=None, theta0=None, A=None, omega=None, window=None):
    """Fig 6: the h of the revised double-shearing model against phi, one curve per averaged i.

    Eq (30) holds h and phi only as h / sin(phi) (docs/theory.md), so for fixed theta_T^0,
    A, omega and window the calibrated h of a target is c sin(phi) with c constant: one
    calibration per target at phi = :data:`FIG6_PHI_REF` (:func:`calibrate_grid`) gives
    every curve exactly, where a grid calibrates each phi again (the test checks the two
    agree to the root tolerance). The result is kept per process (it is immutable), so a
    chart of it costs one calibration per setting.

    Parameters
    ----------
    i_targets : sequence of float, optional
        Averaged i of the curves [deg], each < 0; default the paper's -5 ... -30 deg.
    phi : sequence of float, optional
        Angles of internal friction [deg], 0 < phi <= 90; default 20 ... 50 deg by 0.5 deg.
    tol, theta0, A, omega, window : optional
        As :func:`calibrate_grid` [deg, deg, 1/s, rad/s, deg]; defaults the Fig 6 preset's.

    Returns
    -------
    CalibrationCurves

    Raises
    ------
    ParameterError
        For an input out of range (a target >= 0 among them).
    """
    from .._solving.presets import get_preset

    p = get_preset("fig6")
    targets = tuple(float(real_scalar("i_target", v)) for v in (p["i_targets"] if i_targets is None else i_targets))
    for v in targets:
        if not v < 0:
            raise ParameterError("i_target", v, "an averaged i < 0 [deg] (the locked branch)")
    if phi is None:
        lo, hi, _ = (float(x) for x in p["phi"])
        phi = np.linspace(lo, hi, int(round((hi - lo) / 0.5)) + 1)
    phis = tuple(float(x) for x in np.atleast_1d(array_in_range("phi", phi)).ravel())
    for v in phis:
        if not v > 0:
            raise ParameterError("phi", v, "0 < phi <= 90 [deg]")
    key = (targets, phis,
           float(p["tol_deg"] if tol is None else real_scalar("tol", tol)),
           float(p["theta0"] if theta0 is None else real_scalar("theta0", theta0)),
           float(p["A"] if A is None else real_scalar("A", A)),
           float(p["omega"] if omega is None else real_scalar("omega", omega)),
           tuple(float(w) for w in (p["window_deg"] if window is None else _window(window))))
    return _fig6_curves(*key)


@functools.lru_cache(maxsize=8)
def _fig6_curves(targets, phis, tol, theta0, A, omega, window):
    g = calibrate_grid([FIG6_PHI_REF], list(targets), tol, theta0=theta0, A=A, omega=omega, window=window)
    s_ref = math.sin(math.radians(FIG6_PHI_REF))
    sin_phi = np.sin(np.radians(np.array(phis)))

    def scaled(a):
        out = (np.asarray(a, dtype=float)[0] / s_ref)[:, None] * sin_phi[None, :]
        out.setflags(write=False)
        return out

    ratio = np.asarray(g.h, dtype=float)[0] / s_ref
    ratio.setflags(write=False)
    phi_a = np.array(phis)
    i_a = np.array(targets)
    for a in (phi_a, i_a):
        a.setflags(write=False)
    reason = tuple("" if not r else f"at phi = {FIG6_PHI_REF:g} deg: {r}" for r in g.reason[0])
    return CalibrationCurves(
        phi=phi_a, i_target=i_a, h=scaled(g.h), h_low=scaled(g.h_low), h_high=scaled(g.h_high),
        h_over_sin_phi=ratio, reason=reason, tol=tol,
        settings={"theta0": theta0, "A": A, "omega": omega, "window": window, "phi_ref": FIG6_PHI_REF},
    )
