"""Measures of a solution: the deviation i averaged over a window of rotation (section 4.6).

Degrees at the boundary.
"""

from __future__ import annotations

import numpy as np

from ._validate import ParameterError, real_scalar

__all__ = ["window_mean_i", "rotation_of"]


def rotation_of(result):
    """Total rotation of the strain-rate axes |theta_D - theta_D^0| [deg] at each sample."""
    return np.abs(np.asarray(result.theta_D) - float(result.theta_D[0]))


def window_mean_i(result, window=(120.0, 720.0)):
    """The deviation i averaged over a window of rotation of the strain-rate axes.

    Parameters
    ----------
    result : Result
        A solution of a single-curve model (not the free-rotating band).
    window : (float, float)
        The rotation |theta_D - theta_D^0| [deg] over which i is averaged, low <= high;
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
    try:
        lo, hi = (real_scalar("window", w) for w in window)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ParameterError):
            raise
        raise ParameterError("window", window, "two rotations [deg], low <= high") from None
    if not 0.0 <= lo < hi:
        raise ParameterError("window", window, "0 <= low < high [deg]")
    if result.i is None:
        raise ParameterError("model", result.model, "a model with one theta_T curve (not the band)")
    rot = rotation_of(result)
    if rot[-1] < hi * (1 - 1e-9) and rot.max() < hi * (1 - 1e-9):
        raise ParameterError(
            "window", window,
            f"a window inside the rotation this result covers, 0 to {rot.max():.6g} deg",
        )
    sel = (rot >= lo) & (rot <= hi)
    valid = ~np.ma.getmaskarray(result.i)
    if sel.sum() < 2 or not valid[sel].all():
        raise ParameterError(
            "window", window, "a window where the model has a real solution at every sample"
        )
    t = np.asarray(result.t)[sel]
    i = np.asarray(result.i.filled(np.nan))[sel]
    return float(np.trapezoid(i, t) / (t[-1] - t[0]))
