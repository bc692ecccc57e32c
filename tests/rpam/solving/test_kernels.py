"""The compiled Euler kernel: same numbers with or without a writable cache."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import rpam

CODE = ("import json, rpam; r = rpam.solve('double-shearing', phi=35, method='euler', dt=1e-3); "
        "print(json.dumps([float(x) for x in r.theta_T[::250]]))")


def run_with_cache_dir(path):
    env = dict(os.environ, NUMBA_CACHE_DIR=path)
    p = subprocess.run([sys.executable, "-W", "error", "-c", CODE], capture_output=True, text=True,
                       env=env, timeout=300)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def test_kernel_runs_when_the_cache_cannot_be_written():
    # /dev/null/... can never be created, even by root: numba must fall back to memory
    expected = [float(x) for x in rpam.solve("double-shearing", phi=35, method="euler",
                                             dt=1e-3).theta_T[::250]]
    assert run_with_cache_dir("/dev/null/rpam-cache") == expected


def test_kernel_cache_is_written_and_reused(tmp_path):
    first = run_with_cache_dir(str(tmp_path))
    cached = [f for _, _, files in os.walk(tmp_path) for f in files if f.endswith((".nbi", ".nbc"))]
    assert cached, "numba wrote no cache"
    assert run_with_cache_dir(str(tmp_path)) == first


def test_euler_kernel_matches_a_plain_python_loop():
    # eq (32) written out for 2000 steps at the section 4 settings
    import math

    A, w, phi, dt = 0.04 * math.pi, 0.1 * math.pi, math.radians(35), 1e-2
    th = math.radians(45)
    out = [th]
    for j in range(2000):
        t = j * dt
        th += (-(A / math.sin(phi)) * math.cos(2 * (w * t + th)) - A * math.cos(2 * w * t)) * dt
        out.append(th)
    r = rpam.solve("double-shearing", phi=35, method="euler", dt=dt)
    np.testing.assert_allclose(np.radians(np.asarray(r.theta_T)), out, rtol=0, atol=1e-12)


@pytest.mark.parametrize("t_end", [5e-324, 1e-320, 1e-300])
def test_adaptive_kernel_lands_on_samples_a_few_ulps_apart(t_end):
    # found by tests/rpam/test_fuzz.py: with t_end = 5e-324 the step size underflowed to 0 and the
    # Dormand-Prince loop never advanced; now a step too small to move t lands on the sample
    r = rpam.solve("double-shearing", phi=1.0, theta0=0.0, t_end=t_end)
    assert np.isfinite(r.theta_T).all()
    rate = rpam.solve("double-shearing", phi=1.0, theta0=0.0, t_end=1e-9).theta_T[-1] / 1e-9
    # theta_T(t_end) = rate x t_end, to the few bits a subnormal t_end carries
    assert 0.5 * rate * t_end >= r.theta_T[-1] >= 2.0 * rate * t_end  # rate < 0 here
