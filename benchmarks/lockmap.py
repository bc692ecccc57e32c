"""Timing of a 400 x 400 lock map (rho and mean i per cell, converged) on the machine's cores,
next to a baseline measured in the same run.

    python benchmarks/lockmap.py [--n 400] [--sample 400]

The map: rpam.lock_map over a in [-3, 3], b in [0, 2] (the cache cleared before each run),
i.e. per cell the rotation number from the monodromy matrix (RK4, step count doubled until
its error estimate is below 1e-6) and the mean i over 120-720 deg of rotation from
theta_T^0 = 45 deg (RK4 of the same linear system, steps doubled until the estimate is
below 1e-3 deg), plus a_c(b) for every row; compiled, parallel over cells (numba prange).
Median of 3 runs after warm-up.

The baseline: the plain approach of PERFORMANCE-NOTES.md, one cell at a time from Python
through compiled scalar kernels: rho as the weighted Birkhoff average of the advance per
period over 200 forcing periods of RK4 at 64 steps per period and unit rate (about its
1e-6 convergence; near a_c it needs more), and the same mean i. Timed on a random
subsample of cells and extrapolated to the whole grid.

Also printed: how converged the map is (rho error estimates; rho against the Birkhoff
value and mean i against a 4x finer integration on the subsample).
"""

import argparse
import math
import os
import statistics
import time

import numpy as np

import rpam
from rpam._analysis import lockmap as L
from rpam._analysis import lockmap_kernels as K

A_RANGE, B_RANGE = (-3.0, 3.0), (0.0, 2.0)
TAU1, TAU2 = 2 * math.radians(120.0), 2 * math.radians(720.0)
U0 = 2 * math.radians(45.0)


def timed_map(n):
    L._lock_map_cached.cache_clear()
    t0 = time.perf_counter()
    m = rpam.lock_map(A_RANGE, B_RANGE, n)
    return time.perf_counter() - t0, m


def baseline_cell(a, b):
    n = int(K.steps_per_period(a, b, 64))
    rho, _ = K.birkhoff_rotation_number(a, b, U0, 200, n)
    mu = K.window_mean_u(a, b, U0, TAU1, TAU2, 64)
    return rho, math.degrees(math.pi / 4 - mu / 2)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=400, help="grid points per axis (default 400)")
    ap.add_argument("--sample", type=int, default=400, help="baseline cells (default 400)")
    args = ap.parse_args()
    import numba

    print(f"cores: {os.cpu_count()}, numba threads: {numba.get_num_threads()} "
          f"({numba.threading_layer() if hasattr(numba, 'threading_layer') else '?'})")
    t0 = time.perf_counter()
    rpam.lock_map(A_RANGE, B_RANGE, 4)  # compile or load the kernels
    baseline_cell(0.5, 0.4)
    print(f"warm-up (compile or cache load): {time.perf_counter() - t0:.2f} s")
    try:
        print(f"numba threading layer: {numba.threading_layer()}")
    except Exception:
        pass

    runs = [timed_map(args.n) for _ in range(3)]
    t_map = statistics.median(r[0] for r in runs)
    m = runs[0][1]
    cells = m.rho.size
    print(f"\nmap {args.n} x {args.n} = {cells} cells, a in {A_RANGE}, b in {B_RANGE}")
    print(f"  runs: {', '.join(f'{r[0]:.2f}' for r in runs)} s; median {t_map:.2f} s "
          f"({t_map / cells * 1e6:.1f} us per cell wall, target <= 10 s)")

    rng = np.random.default_rng(5)
    idx = rng.choice(cells, size=min(args.sample, cells), replace=False)
    jj, kk = np.unravel_index(idx, m.rho.shape)
    t0 = time.perf_counter()
    base = [baseline_cell(float(m.a[k]), float(m.b[j])) for j, k in zip(jj, kk)]
    t_cell = (time.perf_counter() - t0) / idx.size
    t_base = t_cell * cells
    print(f"baseline (scalar Birkhoff 200 periods + mean i, one core, {idx.size} cells sampled): "
          f"{t_cell * 1e6:.0f} us per cell -> {t_base:.0f} s for the grid "
          f"({t_base / t_map:.0f}x the map)")

    # convergence
    err = m.rho_err
    over = err > 1e-4
    near = (f" (all within {np.abs(np.abs(m.a[None, :]) - m.a_c[:, None])[over].max():.1e} of "
            "the lock boundary)") if over.any() else ""
    print("\nconvergence of the map:")
    print(f"  rho error estimate: median {np.median(err):.1e}, max {err.max():.1e}; "
          f"cells above 1e-4: {over.sum()} of {cells}{near}")
    rho_b = np.array([r for r, _ in base])
    mi_b = np.array([x for _, x in base])
    d_rho = np.abs(rho_b - m.rho[jj, kk])
    ref = np.array([math.degrees(math.pi / 4 - K.window_mean_u(float(m.a[k]), float(m.b[j]), U0,
                                                                TAU1, TAU2, 256) / 2)
                    for j, k in zip(jj, kk)])
    d_mi = np.abs(ref - m.mean_i[jj, kk])
    print(f"  rho vs Birkhoff (200 periods), sampled: median {np.median(d_rho):.1e}, "
          f"max {d_rho.max():.1e} (Birkhoff's own error dominates near a_c)")
    print(f"  mean i error estimate: median {np.median(m.mean_i_err):.1e}, max "
          f"{m.mean_i_err.max():.1e} deg")
    print(f"  mean i vs direct RK4 of the phase equation at 256 steps/period, sampled: median "
          f"{np.median(d_mi):.1e} deg, max {d_mi.max():.1e} deg (the baseline's 64 steps: max "
          f"{np.abs(mi_b - ref).max():.1e} deg)")
    print(f"  locked cells: {m.locked.sum()} of {cells}")


if __name__ == "__main__":
    main()
