"""Timings of the compiled Euler kernel (eq 32) next to scipy's solve_ivp on the same problem.

    python benchmarks/euler.py

Prints medians of repeated runs after warm-up: 10^6 Euler steps (the paper's dt = 2e-5
over 20 s), Table 1's whole column (six dt down to 2e-7, 16.7 million steps), the same
Euler loop in pure Python (on 10^5 steps, scaled), and solve_ivp (DOP853 at rpam's
tolerances, and RK45 at its defaults) on the same 20 s problem. Ratios are against the
compiled kernel measured in the same run.
"""

import math
import statistics
import time

import numpy as np
from scipy.integrate import solve_ivp

import rpam
from rpam._solving.integrate import ADAPTIVE_ATOL, ADAPTIVE_RTOL

A, W, PHI = 0.04 * math.pi, 0.1 * math.pi, math.radians(35.0)


def median_time(fn, repeat=7):
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def f28(t, th):
    return -(A / math.sin(PHI)) * np.cos(2 * (W * t + th)) - A * np.cos(2 * W * t)


def python_euler(n_steps, dt):
    th = math.pi / 4
    c = 1 / math.sin(PHI)
    for j in range(n_steps):
        t = j * dt
        th += (-(A * c) * math.cos(2 * (W * t + th)) - A * math.cos(2 * W * t)) * dt
    return th


def main():
    rpam.solve("double-shearing", phi=35, method="euler", dt=1e-3)  # compile / load cache
    one = median_time(lambda: rpam.solve("double-shearing", phi=35, method="euler", dt=2e-5))
    dts = [2e-2, 2e-3, 2e-4, 2e-5, 2e-6, 2e-7]
    table = median_time(lambda: [rpam.solve("double-shearing", phi=35, A=0.02 * math.pi, t_end=3,
                                            method="euler", dt=dt, n_points=2) for dt in dts], 3)
    n_table = sum(round(3 / dt) for dt in dts)
    py = median_time(lambda: python_euler(100_000, 2e-4), 3) * 10
    dop = median_time(lambda: solve_ivp(f28, (0, 20), [math.pi / 4], method="DOP853",
                                        t_eval=np.linspace(0, 20, 2001), rtol=ADAPTIVE_RTOL,
                                        atol=ADAPTIVE_ATOL))
    rk45 = median_time(lambda: solve_ivp(f28, (0, 20), [math.pi / 4], t_eval=np.linspace(0, 20, 2001)))
    adaptive = median_time(lambda: rpam.solve("double-shearing", phi=35))
    print(f"{'what':72s} {'median':>10s} {'vs kernel':>10s}")
    rows = [
        ("compiled Euler, 10^6 steps (dt = 2e-5, 20 s), rpam.solve", one),
        (f"compiled Euler, Table 1 column ({n_table / 1e6:.1f} M steps)", table),
        ("pure-Python Euler, 10^6 steps (timed on 10^5, x10)", py),
        ("scipy solve_ivp DOP853 rtol=atol=1e-12, 20 s", dop),
        ("scipy solve_ivp RK45 defaults, 20 s", rk45),
        ("rpam.solve adaptive (compiled Dormand-Prince 5(4) + result arrays), 20 s", adaptive),
    ]
    for name, t in rows:
        print(f"{name:72s} {t * 1e3:8.2f} ms {t / one:9.2f}x")
    print(f"per Euler step: {one / 1e6 * 1e9:.1f} ns compiled, {py / 1e6 * 1e9:.1f} ns pure Python "
          f"({py / one:.0f}x)")
    print(f"targets: 10^6 steps < 50 ms: {'met' if one < 0.05 else 'MISSED'}; "
          f"Table 1 column < 1 s: {'met' if table < 1 else 'MISSED'}")


if __name__ == "__main__":
    main()
