"""The double-shearing type models, one small function each, and their registry.

Every model is a choice of the rotation rate in Harris's unified equation
(16b) with chi = 0 (incompressible):

    2 (vartheta + W12) sin(phi) = (D11 - D22) sin 2 theta_T - 2 D12 cos 2 theta_T

The functions take the rate and spin tensors of any homogeneous planar flow
(not the RPAM formulas), so that any flow of ``rpam._solving.flows`` plugs in.
Angles are degrees at this public boundary (``theta_T``, ``theta_D``, ``phi``)
and rates are degrees per second; the ``_rad`` helpers work in radians and
are what the integrators call.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

__all__ = ["MODELS", "ModelSpec", "get_model", "coaxial", "double_shearing",
           "revised_double_shearing", "free_rotating", "cosserat", "volumetric_rate"]


# --- radian cores shared by the public functions and the integrators ---------------------
def _stress_term(theta, D11, D22, D12):
    """(D11 - D22) sin 2 theta - 2 D12 cos 2 theta: the right-hand side of (16b), radians."""
    return (D11 - D22) * np.sin(2.0 * theta) - 2.0 * D12 * np.cos(2.0 * theta)


def _shearing_coefficient(phi_rad, h=None, chi_rad=0.0):
    """c in d theta_T / dt = c * (right side of 16b) - W12.

    Double-shearing (17b): c = cos chi / (2 sin(phi - chi)).  Revised (25b):
    c = -h cos chi / (2 sin(phi - chi)); h = -1 gives back the double-shearing value.
    chi = 0 gives (18b), (26b) bit for bit (sin(phi - 0) = sin phi, cos 0 = 1).
    """
    s = 2.0 * np.sin(phi_rad - chi_rad) / np.cos(chi_rad)
    with np.errstate(over="ignore", divide="ignore"):  # phi = 0 (never reaches a solve: phi >= PHI_MIN)
        return 1.0 / s if h is None else -np.asarray(h, dtype=float) / s


def _volumetric_rate_rad(theta, D11, D22, D12, phi_rad, chi_rad):
    """D11 + D22 [1/s] from the volumetric equation (17a) = (19a) = (25a), radians."""
    k = np.sin(chi_rad) / np.cos(phi_rad - chi_rad)
    return k * ((D11 - D22) * np.cos(2.0 * theta) + 2.0 * D12 * np.sin(2.0 * theta))


def _shearing_rate_rad(theta, D11, D22, D12, W12, c):
    """d theta_T / dt [rad/s] of the double-shearing family for coefficient ``c``."""
    return c * _stress_term(theta, D11, D22, D12) - W12


def _cosserat_deviation_rad(D11, D22, D12, W12, phi_rad, chi_rad=0.0):
    """The deviation i [rad] of the Cosserat-type model and whether it is real.

    With D_alpha = R cos 2 theta_D, D_beta = R sin 2 theta_D the right side of
    (34b) is R sin 2(theta_T - theta_D), so sin(-2 i) = 4 W12 sin(phi) / R.
    The branch ``|i|`` <= 45 deg is the one of the paper's explicit solution (36).
    """
    R = np.hypot(D11 - D22, 2.0 * D12)
    sin_eff = np.sin(phi_rad - chi_rad) / np.cos(chi_rad)  # sin phi when chi = 0, bit for bit
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.where(R > 0, 4.0 * W12 * sin_eff / np.where(R > 0, R, 1.0), np.inf)
    real = np.abs(x) <= 1.0
    i = np.where(real, -0.5 * np.arcsin(np.clip(x, -1.0, 1.0)), np.nan)
    return i, real, x


# --- public model functions (degrees) -----------------------------------------------------
def coaxial(theta_D):
    """Coaxial reference: the stress axes follow the strain-rate axes.

    Parameters
    ----------
    theta_D : array_like
        Angle of the major principal strain-rate axis [deg].

    Returns
    -------
    theta_T : ndarray
        Angle of the major principal stress axis [deg], equal to ``theta_D`` (i = 0, eq 22).

    Examples
    --------
    >>> float(coaxial(30.0))
    30.0
    """
    return np.array(theta_D, dtype=float)


def volumetric_rate(theta_T, D11, D22, D12, phi, chi):
    """The volumetric strain rate of the dilatant models (the same for all of them).

    Parameters
    ----------
    theta_T : array_like
        Angle of the major principal stress axis [deg] (the least compressive, see
        :func:`rpam.stress_state`).
    D11, D22, D12 : array_like
        The deviatoric part of the rate of deformation [1/s] (extension positive, eq 3).
    phi, chi : array_like
        Angles of internal friction and of dilatancy [deg], 0 <= chi < phi.

    Returns
    -------
    D_v : ndarray
        D11 + D22 [1/s], extension (dilation) positive.

    Notes
    -----
    Eqs (17a) = (19a) = (25a)::

        (D11 + D22) cos(phi - chi) = [(D11 - D22) cos 2 theta_T + 2 D12 sin 2 theta_T] sin chi

    With D_alpha = R cos 2 theta_D, D_beta = R sin 2 theta_D the bracket is R cos 2i: the
    material dilates (D_v > 0) while its stress axes stay within 45 deg of the strain-rate
    axes (``|i|`` < 45 deg), as Mehrabadi & Cowin's dilatancy means, and contracts beyond.

    Examples
    --------
    >>> round(float(volumetric_rate(45.0, 0.0, 0.0, 0.5, 35.0, 5.0)), 6)   # simple shear, i = 0
    0.100639
    """
    return _volumetric_rate_rad(np.radians(theta_T), np.asarray(D11, dtype=float), np.asarray(D22, dtype=float),
                                np.asarray(D12, dtype=float), np.radians(phi), np.radians(chi))


def double_shearing(theta_T, D11, D22, D12, W12, phi, chi=0.0):
    """Spencer's double-shearing model: the rotation rate of the stress axes.

    The rotation rate is that of the principal stresses, vartheta = d theta_T/dt.

    Parameters
    ----------
    theta_T : array_like
        Angle of the major principal stress axis [deg].
    D11, D22, D12 : array_like
        Rate-of-deformation components [1/s], D11 + D22 = 0.
    W12 : array_like
        Spin [1/s].
    phi : array_like
        Angle of internal friction [deg], 1e-6 <= phi <= 90.
    chi : array_like, optional
        Angle of dilatancy [deg], 0 <= chi < phi (default 0: incompressible). The
        volumetric rate is :func:`volumetric_rate`.

    Returns
    -------
    dtheta_T_dt : ndarray
        d theta_T / dt [deg/s].

    Notes
    -----
    Eq (18b):  2 (d theta_T/dt + W12) sin phi = (D11 - D22) sin 2 theta_T - 2 D12 cos 2 theta_T.
    Dilatant, eq (17b): sin phi becomes sin(phi - chi) and the right side is multiplied by cos chi.
    Under the RPAM field, eq (28): d theta_T/dt = -(A/sin phi) cos 2(wt + theta_T) - A cos 2wt.

    References
    ----------
    A. J. M. Spencer (1964); Jiang & Harris, eqs (18b), (27), (28).

    Examples
    --------
    >>> round(float(double_shearing(45.0, 0.0, 0.0, 1.0, 1.0, 30.0)), 6)   # at t = 0 of RPAM, A = 1
    -57.29578
    """
    c = _shearing_coefficient(np.radians(phi), None, np.radians(chi))
    return np.degrees(_shearing_rate_rad(np.radians(theta_T), D11, D22, D12, W12, c))


def revised_double_shearing(theta_T, D11, D22, D12, W12, phi, h, chi=0.0):
    """Jiang & Harris's revised double-shearing model: the rotation rate of the stress axes.

    The rotation rate is the first approximation of the averaged micro pure
    rotation rate, vartheta = -((h + 1)/h) W12 - (d theta_T/dt)/h, eq (24).

    Parameters
    ----------
    theta_T : array_like
        Angle of the major principal stress axis [deg].
    D11, D22, D12 : array_like
        Rate-of-deformation components [1/s], D11 + D22 = 0.
    W12 : array_like
        Spin [1/s].
    phi : array_like
        Angle of internal friction [deg], 1e-6 <= phi <= 90.
    chi : array_like, optional
        Angle of dilatancy [deg], 0 <= chi < phi (default 0: incompressible). The
        volumetric rate is :func:`volumetric_rate`.
    h : array_like
        Model parameter [-], h >= 0.  h = -1 gives back :func:`double_shearing`
        (against the micro-analysis of the paper, accepted only for that check).

    Returns
    -------
    dtheta_T_dt : ndarray
        d theta_T / dt [deg/s].

    Notes
    -----
    Eq (26b): -(2/h)(d theta_T/dt + W12) sin phi = (D11 - D22) sin 2 theta_T - 2 D12 cos 2 theta_T.
    Dilatant, eq (25b): sin phi becomes sin(phi - chi) and the right side is multiplied by cos chi.
    Under the RPAM field, eq (30): d theta_T/dt = (A h/sin phi) cos 2(wt + theta_T) - A cos 2wt.

    Examples
    --------
    >>> round(float(revised_double_shearing(0.0, 0.0, 0.0, 1.0, 1.0, 30.0, 2.0)), 5)  # RPAM t = 0, A = 1
    171.88734
    """
    c = _shearing_coefficient(np.radians(phi), h, np.radians(chi))
    return np.degrees(_shearing_rate_rad(np.radians(theta_T), D11, D22, D12, W12, c))


def free_rotating(theta_D, phi):
    """de Josselin de Jong's double-sliding free-rotating model: the admissible band of theta_T.

    The model leaves the rotation rate indeterminate; non-negative dissipation on
    both slip lines (21) restricts the deviation angle i = theta_D - theta_T to
    -phi/2 <= i <= phi/2, eq (23).

    Parameters
    ----------
    theta_D : array_like
        Angle of the major principal strain-rate axis [deg].
    phi : float
        Angle of internal friction [deg].

    Returns
    -------
    theta_T_lower, theta_T_upper : ndarray
        Bounds of the admissible theta_T [deg]: theta_D - phi/2 and theta_D + phi/2.

    Examples
    --------
    >>> [float(v) for v in free_rotating(45.0, 35.0)]
    [27.5, 62.5]
    """
    theta_D = np.asarray(theta_D, dtype=float)
    half = 0.5 * np.asarray(phi, dtype=float)
    return theta_D - half, theta_D + half


def cosserat(D11, D22, D12, W12, phi, theta_D):
    """Cosserat-type double-shearing model (vartheta = W12): explicit theta_T.

    Parameters
    ----------
    D11, D22, D12 : array_like
        Rate-of-deformation components [1/s], D11 + D22 = 0.
    W12 : array_like
        Spin [1/s].
    phi : float
        Angle of internal friction [deg].
    theta_D : array_like
        Angle of the major principal strain-rate axis [deg] (continuous in time).

    Returns
    -------
    theta_T : numpy.ma.MaskedArray
        Angle of the major principal stress axis [deg]; masked where (34b) has
        no real solution, ``|4 W12 sin phi / |D_alpha + i D_beta|| > 1``.

    Notes
    -----
    Eq (34b): 4 W12 sin phi = (D11 - D22) sin 2 theta_T - 2 D12 cos 2 theta_T.
    Under the RPAM field, eq (36): theta_T = 1/2 arccos(-2 sin phi cos 2wt) - wt,
    real at every t only for phi <= 30 deg.

    Examples
    --------
    >>> round(float(cosserat(0.0, 0.0, 1.0, 1.0, 20.0, 45.0)), 6)   # t = 0 of RPAM at phi = 20
    66.580089
    """
    i, real, _ = _cosserat_deviation_rad(D11, D22, D12, W12, np.radians(phi))
    theta_T = np.asarray(theta_D, dtype=float) - np.degrees(i)
    return np.ma.masked_array(theta_T, mask=~real)


COSSERAT_NO_SOLUTION = (
    "no real solution of eq (34b)/(36): |4 W12 sin(phi) / 2|D|| > 1 "
    "(under the RPAM field: |2 sin(phi) cos(2 omega t)| > 1, which happens for phi > 30 deg)"
)


@dataclass(frozen=True)
class ModelSpec:
    """A registered model: its name, function, how it is solved, and its equations."""

    name: str
    function: Callable
    kind: str  # "rate" (integrated), "explicit", "band" or "coaxial"
    title: str
    equations: str  # the general form
    rpam_equations: str  # the form under the designed field
    uses_h: bool = False
    #: False where some valid parameters leave the model without a real solution over part
    #: of a run (the Cosserat-type model for phi > 30 deg, eq 36): its results can be masked.
    always_real: bool = True

    @property
    def integrated(self) -> bool:
        return self.kind == "rate"


#: Model name -> :class:`ModelSpec` (the rotation-rate choices of eq 16), in the paper's order.
MODELS: dict[str, ModelSpec] = {
    spec.name: spec
    for spec in (
        ModelSpec("coaxial", coaxial, "coaxial", "Coaxial", "(22) with i = 0", "theta_T = theta_D"),
        ModelSpec(
            "double-shearing", double_shearing, "rate", "Double-shearing (Spencer)", "(18b)", "(28)"
        ),
        ModelSpec(
            "revised-double-shearing",
            revised_double_shearing,
            "rate",
            "Revised double-shearing",
            "(24), (26b)",
            "(30)",
            uses_h=True,
        ),
        ModelSpec(
            "free-rotating",
            free_rotating,
            "band",
            "Double-sliding free-rotating (band)",
            "(21)-(23)",
            "(23)",
        ),
        ModelSpec(
            "cosserat", cosserat, "explicit", "Cosserat-type", "(34b)", "(35), (36)", always_real=False
        ),
    )
}


def get_model(name: str) -> ModelSpec:
    """Look a model up by its registry name; the error lists the names that exist."""
    try:
        return MODELS[name]
    except (KeyError, TypeError):
        from .validate import ParameterError

        raise ParameterError("model", name, "one of " + ", ".join(MODELS)) from None
