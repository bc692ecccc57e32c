"""Validation of every public input: one error type that names the parameter, its value
and the allowed range.  Angles are degrees here, as at every public boundary."""

from __future__ import annotations

import math
import numbers

import numpy as np

__all__ = ["ParameterError", "LIMITS", "PHI_MIN", "EULER_STABILITY_LIMIT"]


class ParameterError(ValueError):
    """An input outside its allowed range.

    Attributes
    ----------
    name : str
        The parameter, as the API spells it (``phi``, ``h``, ``dt`` ...).
    value : object
        The value given.
    allowed : str
        The allowed range or choices, with units.
    """

    def __init__(self, name, value, allowed, detail=""):
        self.name = name
        self.value = value
        self.allowed = allowed
        msg = f"{name} = {value!r} is not allowed: {allowed}"
        if detail:
            msg += f" ({detail})"
        super().__init__(msg)


#: Smallest angle of friction of the rate models [deg]. Their coefficient 1 / (2 sin phi)
#: (eqs 18b, 26b) is then at most 2.9e7, so that every rate, the work bound of an adaptive
#: solve and every Euler angle stay finite for all inputs that the other limits accept (a
#: subnormal phi made 1 / sin phi infinite: issue 12). No granular material comes near it;
#: the limit phi -> 0 of eq (33) is still approached as closely as a solve can resolve.
PHI_MIN = 1.0e-6

#: Parameter -> (low, high, low inclusive, high inclusive, unit). These bounds keep every
#: solve finite and its work bounded; see the README for why each is where it is.
LIMITS = {
    "phi": (PHI_MIN, 90.0, True, True, "deg"),
    "phi_band": (0.0, 90.0, True, True, "deg"),
    "h": (0.0, 1000.0, True, True, ""),
    "chi": (0.0, 90.0, True, False, "deg"),  # and chi < phi, checked with phi
    "theta0": (-3600.0, 3600.0, True, True, "deg"),
    "A": (0.0, 100.0, False, True, "1/s"),
    "omega": (-100.0, 100.0, True, True, "rad/s"),
    "gamma_dot": (-100.0, 100.0, True, True, "1/s"),
    "gamma_dot_cyclic": (0.0, 100.0, False, True, "1/s"),  # the peak rate of cyclic simple shear
    "gamma_amplitude": (1.0e-6, 100.0, True, True, ""),  # so gamma_dot / gamma_a <= 1e8 1/s
    "rate": (0.0, 100.0, False, True, "1/s"),  # pure shear's principal stretching rate
    "angle": (-360.0, 360.0, True, True, "deg"),  # pure shear's major stretching axis
    "t_end": (0.0, 1.0e5, False, True, "s"),
    "dt": (0.0, 10.0, False, True, "s"),
    "n_points": (2, 200_001, True, True, ""),
}

#: Largest number of Euler steps of one call, all sets together (about 2.5 s of compiled work).
MAX_EULER_STEPS = 100_000_000
#: Largest (rate scale x duration) an adaptive solve takes on; beyond it the
#: solution turns by thousands of radians and an explicit solver would hang.
MAX_ADAPTIVE_WORK = 2.0e4
#: Euler's method (32) is stable for a locally linear problem only while dt x max|df/dtheta_T|
#: stays below this (``|1 + dt lambda|`` <= 1 for real lambda < 0); beyond it the steps do not
#: approximate the solution, and a Result says so (``success`` False, the message why).
EULER_STABILITY_LIMIT = 2.0
#: Largest batch (number of parameter sets) of one call.
MAX_BATCH = 100_000
#: Largest number of samples of one call, all sets together (n_sets x n_points).
MAX_SAMPLES = 20_000_000


def describe(name):
    lo, hi, lo_in, hi_in, unit = LIMITS[name]
    left = "<=" if lo_in else "<"
    right = "<=" if hi_in else "<"
    key = {"phi_band": "phi", "gamma_dot_cyclic": "gamma_dot"}.get(name, name)
    u = f" [{unit}]" if unit else ""
    return f"{_fmt(lo)} {left} {key} {right} {_fmt(hi)}{u}"


def _fmt(x):
    return f"{x:g}"


def real_scalar(name, value):
    """``value`` as a finite float, or ParameterError naming ``name``."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise ParameterError(name, value, "a finite real number")
    try:
        v = float(value)
    except (OverflowError, ValueError):
        raise ParameterError(name, value, "a finite real number") from None
    if not math.isfinite(v):
        raise ParameterError(name, value, "a finite real number")
    return v


def in_range(name, value, key=None):
    """``value`` as a float inside LIMITS[key or name], or ParameterError."""
    key = key or name
    v = real_scalar(name, value)
    lo, hi, lo_in, hi_in, _ = LIMITS[key]
    ok_lo = v >= lo if lo_in else v > lo
    ok_hi = v <= hi if hi_in else v < hi
    if not (ok_lo and ok_hi):
        raise ParameterError(name, value, describe(key))
    return v


def chi_value(chi, phi):
    """The angle of dilatancy ``chi`` [deg] as a float, 0 <= chi < ``phi`` (the smallest phi
    of a batch), or ParameterError naming chi."""
    chi = in_range("chi", chi)
    if not chi < phi:
        raise ParameterError("chi", chi, f"0 <= chi < phi (here phi = {phi:g}) [deg]")
    return chi


def array_in_range(name, values, key=None):
    """Every element of ``values`` checked as :func:`in_range`; returns a float array."""
    arr = np.asarray(values, dtype=object).ravel()
    if arr.size == 0:
        raise ParameterError(name, values, "at least one value")
    if arr.size > MAX_BATCH:
        raise ParameterError(name, f"<{arr.size} values>", f"at most {MAX_BATCH} values")
    out = np.empty(arr.size)
    for k, v in enumerate(arr):
        out[k] = in_range(name, v, key)
    return out.reshape(np.shape(values))


def h_value(value, allow_minus_one=True):
    """h >= 0, or exactly -1 (the double-shearing check of eq 24)."""
    v = real_scalar("h", value)
    if allow_minus_one and v == -1.0:
        return v
    try:
        return in_range("h", v)
    except ParameterError:
        raise ParameterError(
            "h", value, describe("h") + ", or exactly -1 (gives back double-shearing)"
        ) from None


def n_points_value(value):
    """A whole number of samples inside LIMITS["n_points"]."""
    allowed = "a whole number, " + describe("n_points")
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise ParameterError("n_points", value, allowed)
    if not isinstance(value, numbers.Integral):
        v = real_scalar("n_points", value)
        if v != int(v):
            raise ParameterError("n_points", value, allowed)
        value = int(v)
    lo, hi, *_ = LIMITS["n_points"]
    if not lo <= int(value) <= hi:
        raise ParameterError("n_points", value, allowed)
    return int(value)


def choice(name, value, choices):
    if not isinstance(value, str) or value not in choices:
        raise ParameterError(name, value, "one of " + ", ".join(choices))
    return value
