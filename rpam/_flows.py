"""Homogeneous planar flows: rate tensor D, spin W and accumulated strain E at any time.

Every flow here is isochoric (D11 + D22 = 0) and homogeneous, so the models of
``rpam._models`` only ever see the four numbers D11, D22, D12, W12 at a time t.
Angles are radians inside this module; the public :class:`Flow` methods that
return angles say so in their names (``theta_D`` is in radians here, degrees in
:class:`rpam.Result`).

A new flow is one small class with ``code`` (its number in the compiled kernel),
``rates`` and ``strain``, registered in :data:`FLOWS`, plus one branch in
``rpam._kernels._flow_rates``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Flow", "RPAMFlow", "SimpleShearFlow", "FLOWS", "make_flow"]


def _sinc(x):
    """sin(x)/x with the limit 1 at x = 0 (numpy's sinc is normalised by pi)."""
    return np.sinc(np.asarray(x, dtype=float) / np.pi)


@dataclass(frozen=True)
class Flow:
    """Base of the homogeneous planar flows (all isochoric)."""

    code = -1
    name = "flow"
    equations = ""

    def params(self) -> tuple[float, float]:
        """The two numbers the compiled kernel receives for this flow."""
        raise NotImplementedError

    def rates(self, t):
        """D11, D22, D12, W12 [1/s] at times ``t`` [s] (arrays of t's shape)."""
        raise NotImplementedError

    def strain(self, t):
        """E11, E22, E12 [-] at times ``t`` [s]: E_ij = integral of D_ij from 0 to t, eq (2)."""
        raise NotImplementedError

    # Derived quantities, the same for every flow -------------------------------------
    def deviators(self, t):
        """E_alpha, E_beta, D_alpha, D_beta, eq (6): E11 - E22, 2 E12, D11 - D22, 2 D12."""
        E11, E22, E12 = self.strain(t)
        D11, D22, D12, _ = self.rates(t)
        return E11 - E22, 2.0 * E12, D11 - D22, 2.0 * D12

    def theta_D(self, t):
        """Angle of the major principal strain-rate axis [rad], eq (7b), continuous in t."""
        _, _, Da, Db = self.deviators(t)
        return 0.5 * np.unwrap(np.arctan2(Db, Da))

    def theta_E(self, t):
        """Angle of the major principal strain axis [rad], eq (7a), continuous in t."""
        Ea, Eb, _, _ = self.deviators(t)
        return 0.5 * np.unwrap(np.arctan2(Eb, Ea))

    def rate_scale(self) -> float:
        """An upper bound of |D| and |W| [1/s], used to bound the work of a solve."""
        raise NotImplementedError

    def forcing_rate(self) -> float:
        """How fast the rates themselves turn [rad/s] (0 for a steady flow)."""
        return 0.0

    def deviator_radius_max(self) -> float:
        """The largest radius of the strain-rate circle over all t [1/s]:
        max sqrt(D_alpha^2 + D_beta^2), eq (6). The rate models' right-hand side
        c (D_alpha sin 2 theta_T - D_beta cos 2 theta_T) - W12 changes with theta_T at
        most 2 |c| times this, which sets Euler's stability limit."""
        raise NotImplementedError


@dataclass(frozen=True)
class RPAMFlow(Flow):
    """The designed velocity field of RPAM, eq (8).

    V1 = 2 A X2 cos 2wt + A X1 sin 2wt,  V2 = -A X2 sin 2wt.

    Parameters
    ----------
    A : float
        Rate amplitude [1/s].
    omega : float
        Angular rate of the principal axes [rad/s]; positive turns them clockwise.

    Notes
    -----
    D11 = A sin 2wt = -D22, D12 = W12 = A cos 2wt                        (9)
    E11 = (A/2w)(1 - cos 2wt) = -E22, E12 = (A/2w) sin 2wt             (10)
    theta_E = pi/4 - wt/2, theta_D = pi/4 - wt                          (14)
    """

    A: float
    omega: float
    code = 0
    name = "rpam"
    equations = "(8)-(15)"

    def params(self):
        return float(self.A), float(self.omega)

    def rates(self, t):
        t = np.asarray(t, dtype=float)
        s = np.sin(2.0 * self.omega * t)
        c = np.cos(2.0 * self.omega * t)
        return self.A * s, -self.A * s, self.A * c, self.A * c

    def strain(self, t):
        t = np.asarray(t, dtype=float)
        wt = self.omega * t
        # (A/2w)(1 - cos 2wt) = A t sin(wt) sinc(wt); (A/2w) sin 2wt = A t sinc(2wt):
        # the same numbers, with the omega -> 0 limit (steady pure shear) included.
        E11 = self.A * t * np.sin(wt) * _sinc(wt)
        E12 = self.A * t * _sinc(2.0 * wt)
        return E11, -E11, E12

    def theta_D(self, t):
        return np.pi / 4 - self.omega * np.asarray(t, dtype=float)

    def theta_E(self, t):
        return np.pi / 4 - 0.5 * self.omega * np.asarray(t, dtype=float)

    def rate_scale(self):
        return abs(self.A)

    def forcing_rate(self):
        return 2.0 * abs(self.omega)

    def deviator_radius_max(self):
        return 2.0 * abs(self.A)  # D_alpha^2 + D_beta^2 = 4 A^2, eq (13)


@dataclass(frozen=True)
class SimpleShearFlow(Flow):
    """Simple shear, V1 = gamma_dot X2, V2 = 0.

    Parameters
    ----------
    gamma_dot : float
        Shear rate [1/s].

    Notes
    -----
    D11 = D22 = 0, D12 = W12 = gamma_dot / 2; E12 = gamma_dot t / 2.
    theta_D = theta_E = 45 deg for gamma_dot > 0 (-45 deg for gamma_dot < 0).
    """

    gamma_dot: float
    code = 1
    name = "simple-shear"
    equations = "V1 = gamma_dot X2, V2 = 0"

    def params(self):
        return float(self.gamma_dot), 0.0

    def rates(self, t):
        t = np.asarray(t, dtype=float)
        half = 0.5 * self.gamma_dot * np.ones_like(t)
        zero = np.zeros_like(t)
        return zero, zero, half, half

    def strain(self, t):
        t = np.asarray(t, dtype=float)
        zero = np.zeros_like(t)
        return zero, zero, 0.5 * self.gamma_dot * t

    def theta_D(self, t):
        t = np.asarray(t, dtype=float)
        return np.full_like(t, np.copysign(np.pi / 4, self.gamma_dot))

    theta_E = theta_D  # E is parallel to D at every t > 0

    def rate_scale(self):
        return abs(self.gamma_dot)

    def deviator_radius_max(self):
        return abs(self.gamma_dot)  # D_alpha = 0, D_beta = gamma_dot


FLOWS = {"rpam": RPAMFlow, "simple-shear": SimpleShearFlow}


def make_flow(name: str, *, A=None, omega=None, gamma_dot=None) -> Flow:
    """Build a flow by its registry name from already validated parameters."""
    if name == "rpam":
        return RPAMFlow(A=float(A), omega=float(omega))
    if name == "simple-shear":
        return SimpleShearFlow(gamma_dot=float(gamma_dot))
    raise KeyError(name)
