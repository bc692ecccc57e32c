"""Timings of fitting measured data (rpam.fit, rpam.compare) beside one solve, in one run.

    python benchmarks/fit.py [--repeat 7]

The data: rpam.solve("revised-double-shearing", phi=35, h=2) at 2001 points (the solver's
default grid) with seeded Gaussian noise of 1 deg on theta_T, sigma given. Prints medians
after a warm-up (numba's compilation and scipy's import are not counted): one solve of the
same model, a fit of h from a start 50 % off with its profile-likelihood interval, the same
fit without the interval, and rpam.compare over the four default models (coaxial,
double-shearing, revised-double-shearing, cosserat). Ratios are against the one solve.
Target (issue 16): the fit of h <= 0.5 s on this machine.

    python benchmarks/fit.py --coverage 400

runs the coverage check of tests/rpam/fitting/test_fit.py::test_coverage_with_ar1_noise on more
seeds (issue 34, item 6): rpam's revised model (h = 2, 2001 points) with AR(1) noise of rho = 0.9
and 1 deg innovations; how often the 95 % interval holds h = 2 with the default errors="auto"
(AR(1) here) and with errors="white", the median widths and the median rho, and the time per fit.
"""

import argparse
import sys
from pathlib import Path

import numpy as np

import rpam

sys.path.insert(0, str(Path(__file__).resolve().parent))
from euler import median_time  # noqa: E402  (the same timing as the other benchmarks)

MODEL = "revised-double-shearing"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--coverage", type=int, metavar="SEEDS", help="run the AR(1) coverage check on SEEDS seeds")
    args = ap.parse_args(argv)
    if args.coverage:
        return coverage(args.coverage)
    r = rpam.solve(MODEL, phi=35, h=2)
    y = np.asarray(r.theta_T) + np.random.default_rng(1).normal(0.0, 1.0, r.t.size)
    data = rpam.Measured.from_arrays(r.t, theta_T=y, sigma=1.0)
    # warm-up: compile and import everything once
    f = rpam.fit(data, MODEL, phi=35, start={"h": 3.0})
    rpam.compare(data)

    t_solve = median_time(lambda: rpam.solve(MODEL, phi=35, h=2), args.repeat)
    t_fit = median_time(lambda: rpam.fit(data, MODEL, phi=35, start={"h": 3.0}), args.repeat)
    t_fit0 = median_time(lambda: rpam.fit(data, MODEL, phi=35, start={"h": 3.0}, intervals=False), args.repeat)
    t_cmp = median_time(lambda: rpam.compare(data), args.repeat)
    iv = f.intervals["h"]
    print(f"data: {r.t.size} points of theta_T, sigma = 1 deg; fit h = {f.estimates['h']:.4f}, "
          f"interval = [{iv.low:.4f}, {iv.high:.4f}] (true h = 2)")
    print(f"{'one solve (' + MODEL + ', 2001 points)':<52} {t_solve * 1e3:9.2f} ms   1.0x")
    for label, t in ((f"fit h, with its 95 % profile interval ({f.nfev} model evaluations)", t_fit),
                     ("fit h, no interval", t_fit0),
                     ("compare, 4 models (intervals off)", t_cmp)):
        print(f"{label:<52} {t * 1e3:9.2f} ms {t / t_solve:6.1f}x")
    print(f"target: fit h <= 500 ms: {'met' if t_fit <= 0.5 else 'NOT met'} ({t_fit * 1e3:.0f} ms)")


def coverage(seeds, rho=0.9, sd=1.0):
    import time

    r = rpam.solve(MODEL, phi=35, h=2)
    th = np.asarray(r.theta_T)
    rpam.fit(rpam.Measured.from_arrays(r.t, theta_T=th), MODEL, phi=35)  # warm-up
    out = {"auto": [], "white": []}
    t0 = time.perf_counter()
    for seed in range(seeds):
        u = np.random.default_rng(seed).normal(0.0, sd, th.size)
        e = np.empty(th.size)
        e[0] = u[0] / np.sqrt(1.0 - rho * rho)
        for k in range(1, th.size):
            e[k] = rho * e[k - 1] + u[k]
        m = rpam.Measured.from_arrays(r.t, theta_T=th + e)
        for errors in out:
            f = rpam.fit(m, MODEL, phi=35, errors=errors)
            iv = f.intervals["h"]
            out[errors].append((iv.low <= 2.0 <= iv.high, iv.width, f.rho))
    dt = (time.perf_counter() - t0) / (2 * seeds)
    print(f"AR(1) noise rho = {rho}, innovations {sd} deg, {th.size} points, {seeds} seeds, h = 2:")
    for errors, v in out.items():
        a = np.array(v, dtype=float)
        extra = f", median rho {np.median(a[:, 2]):.3f}" if errors == "auto" else ""
        print(f"  errors={errors!r:8}: 95 % interval holds h = 2 in {int(a[:, 0].sum())} of {seeds} "
              f"({100 * a[:, 0].mean():.1f} %), median width {np.median(a[:, 1]):.4f}{extra}")
    print(f"  {dt * 1e3:.0f} ms per fit (mean of both)")


if __name__ == "__main__":
    main()
