"""Why Table 1's last printed digit differs from ours by 1-2 units: the hypotheses, measured.

    python docs/table1_digits.py

Each variant integrates the paper's Euler scheme (eq 32) for the double-shearing model,
phi = 35 deg, theta_T0 = 45 deg, A = 0.02 pi, omega = 0.1 pi, to t = 3 s, for the six steps of
Table 1, and prints (ours - printed) in units of 1e-6 deg.  See REPRODUCTION.md, Table 1.
"""

import math

import numba
import numpy as np

PAPER = np.array([52.020569, 52.119651, 52.129535, 52.130523, 52.130622, 52.130632])
DTS = [2e-2, 2e-3, 2e-4, 2e-5, 2e-6, 2e-7]


@numba.njit(cache=False)
def euler(A, om, sin_phi, th0, dt, n, accumulate):
    th = th0
    t = 0.0
    for j in range(n):
        tj = t if accumulate else j * dt  # t^{j+1} = t^j + dt, or t^j = j dt
        a = 2.0 * om * tj
        D = A * math.sin(a)
        C = A * math.cos(a)
        th += (0.5 / sin_phi * (2.0 * D * math.sin(2.0 * th) - 2.0 * C * math.cos(2.0 * th)) - C) * dt
        t += dt
    return th


def run(pi_field=math.pi, pi_deg=math.pi, accumulate=False, f32=False, theta0_deg=45.0):
    c = (lambda x: float(np.float32(x))) if f32 else float
    A, om = c(0.02 * pi_field), c(0.1 * pi_field)
    s, th0 = c(math.sin(35.0 * pi_deg / 180.0)), c(theta0_deg * pi_deg / 180.0)
    return np.array([euler(A, om, s, th0, dt, int(round(3.0 / dt)), accumulate) * 180.0 / pi_deg
                     for dt in DTS])


VARIANTS = {
    "double precision, t^j = j dt (rpam)": {},
    "t accumulated, t^{j+1} = t^j + dt": {"accumulate": True},
    "pi = 3.1416": {"pi_field": 3.1416, "pi_deg": 3.1416},
    "pi = 3.14159": {"pi_field": 3.14159, "pi_deg": 3.14159},
    "pi = 3.141593": {"pi_field": 3.141593, "pi_deg": 3.141593},
    "pi = 3.1415926 (Fortran-style)": {"pi_field": 3.1415926, "pi_deg": 3.1415926},
    "constants in single precision": {"f32": True},
    "theta_T0 = 44.999999 deg": {"theta0_deg": 44.999999},
}

if __name__ == "__main__":
    print(f"{'variant':40s}  (ours - printed) [1e-6 deg] for dt = " + ", ".join(f"{d:.0e}" for d in DTS))
    for name, kw in VARIANTS.items():
        v = run(**kw)
        d = (v - PAPER) * 1e6
        same = np.all(np.round(v, 6) == PAPER)
        print(f"{name:40s}  " + " ".join(f"{x:6.2f}" for x in d) + ("   all six digits equal" if same else ""))
