"""The solvers' arrays are bit for bit those recorded: every model, the analytic RPAM field and
simple shear, cyclic simple shear and a table flow (the kernels' piecewise paths), both
integrators, a batch and a lock map, each hashed (sha256 over every array's dtype, shape and
bytes, masks included) and compared with HASHES, recorded from the code before the kernels
were refactored (issue 33: the RK4 stage helper of the lock-map kernels).

A deliberate change of the numbers is a new record, never an edit of the solvers to match:

    python -m tests.rpam.test_bitwise     # prints HASHES for the current code
"""

import dataclasses
import hashlib
import math
import os
import tempfile

import numpy as np
import pytest

import rpam

PHI = 35.0

TABLE = "t_s,L11_per_s,L12_per_s,L21_per_s,L22_per_s\n" + "".join(
    f"{t!r},{0.1 * math.sin(0.6 * t)!r},{0.2 * math.cos(0.6 * t)!r},0.0,{-0.1 * math.sin(0.6 * t)!r}\n"
    for t in np.linspace(0.0, 20.0, 41).tolist())


def _arrays(obj, prefix=""):
    """(name, array) for every array reachable through dataclass fields, mappings and tuples."""
    if isinstance(obj, np.ndarray):
        yield prefix, np.ma.getdata(obj)
        if np.ma.isMaskedArray(obj):
            yield prefix + ".mask", np.ma.getmaskarray(obj)
    elif dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        for f in dataclasses.fields(obj):
            yield from _arrays(getattr(obj, f.name), f"{prefix}.{f.name}")
    elif isinstance(obj, dict) or hasattr(obj, "items") and callable(obj.items):
        for k, v in obj.items():
            yield from _arrays(v, f"{prefix}[{k}]")
    elif isinstance(obj, (list, tuple)):
        for k, v in enumerate(obj):
            yield from _arrays(v, f"{prefix}[{k}]")
    elif isinstance(obj, float):
        yield prefix, np.asarray(obj)


def digest(obj):
    h = hashlib.sha256()
    n = 0
    for name, a in _arrays(obj):
        a = np.ascontiguousarray(a)
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
        n += 1
    assert n > 0
    return h.hexdigest()


def _fit_case():
    """The fitter's own use of the Dormand-Prince kernel (onto the data's times, many sets)."""
    truth = rpam.solve("revised-double-shearing", phi=PHI, h=1.7, t_end=10.0, n_points=41)
    data = rpam.read_measured(truth.to_csv())
    fit = rpam.fit(data, "revised-double-shearing", free=("h", "phi"), intervals=False)
    return [fit.fitted, fit.residuals, fit.estimates]


def _cases(table_path):
    cases = {}
    for model, spec in rpam.MODELS.items():
        for method in ("adaptive", "euler") if spec.kind == "rate" else ("adaptive",):
            kw = dict(phi=PHI, method=method, t_end=8.0, h=2.0 if spec.uses_h else None)
            if method == "euler":
                kw["dt"] = 1e-3
            cases[f"rpam/{model}/{method}"] = lambda m=model, kw=kw: rpam.solve(m, **kw)
            cases[f"simple-shear/{model}/{method}"] = lambda m=model, kw=kw: rpam.solve(
                m, flow="simple-shear", gamma_dot=0.3, **kw)
    for method in ("adaptive", "euler"):
        kw = dict(phi=PHI, method=method, t_end=12.0, h=2.0)
        if method == "euler":
            kw["dt"] = 1e-3
        cases[f"cyclic/revised/{method}"] = lambda kw=kw: rpam.solve(
            "revised-double-shearing", flow="cyclic-simple-shear", gamma_dot=0.3,
            gamma_amplitude=0.5, **kw)
        cases[f"table/double-shearing/{method}"] = lambda kw=kw: rpam.solve(
            "double-shearing", flow="table", flow_file=table_path, **{**kw, "h": None})
    cases["batch/revised/adaptive"] = lambda: rpam.solve_batch(
        "revised-double-shearing", phi=PHI, h=[0.5, 1.0, 1.5, 2.0, 4.0], t_end=10.0)
    cases["batch/double-shearing/euler"] = lambda: rpam.solve_batch(
        "double-shearing", phi=[20.0, 35.0, 50.0], method="euler", dt=1e-3, t_end=5.0)
    cases["fit/revised/h"] = lambda: _fit_case()
    cases["lock_map/21"] = lambda: rpam.lock_map(n=21)
    cases["lock_map/window"] = lambda: rpam.lock_map((-2.0, 1.0), (0.1, 1.5), n=9, theta0=30.0,
                                                     window=(60.0, 360.0))
    cases["rotation_number"] = lambda: [rpam.rotation_number(a, 0.8) for a in np.linspace(-2, 2, 9)]
    cases["mean_i_ab"] = lambda: [rpam.mean_i_ab(a, 0.5) for a in np.linspace(-3, -1.2, 5)]
    cases["lock_boundary"] = lambda: [rpam.lock_boundary(b) for b in (0.1, 0.7, 1.9)]
    return cases


@pytest.fixture(scope="module")
def table_path():
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "flow.csv")
        with open(path, "w") as fh:
            fh.write(TABLE)
        yield path


#: Recorded from the code of commit 9c0fb37 (before any kernel change).
HASHES = {
    'batch/double-shearing/euler': 'fe115d072af8fbdc99aa9d664793fafb387d5a0096b02cd195893d7f5ea3aa80',
    'batch/revised/adaptive': '14ee63223c5c065f13bf55d4397d25140a4aa23609b134f6a700ddc0599ea725',
    'cyclic/revised/adaptive': '37f528b71095b2883a216861eb7d953d0edc690a706f39dc333bee4af403468f',
    'cyclic/revised/euler': '01fd9b97dbafd02013cc91952aacea9d69295a73ce2ca663821aaad77bd517f2',
    'fit/revised/h': '09a4fe97742c922ac223c71843f6416162128d44b84cbc7fbe09b0d3aca11c95',
    'lock_boundary': 'b705a69441396c7b75db64666a50a371aa335f80749dfa5c7947e58ee7097f01',
    'lock_map/21': '40dd17bcbf7e1b3010e8de14031432f0c83a83f620e09eb337195d4b2603ae8b',
    'lock_map/window': 'ffbb4aeaacb266919841a22b3f83891c380d8adf664c7c748ef3d436db49b034',
    'mean_i_ab': '4233192f270549f242a2db92993024b1958882eaa46ab0aa47e40eb7e5733103',
    'rotation_number': '4b175c142760caa28e533df5061828298f05f520e0dfdc33a0e130e682f1a4a1',
    'rpam/coaxial/adaptive': 'd56928097b7936fa40d3c6d63cd87aee32b9daddb871c51d0fbd942dd0b042ec',
    'rpam/cosserat/adaptive': '9012c59d4140e0cfa2847c1a8fa41efeaf4cca4d3e6b26bd19d2ce1f00bd1142',
    'rpam/double-shearing/adaptive': '39e9140bad03af20a913733fa347efe5e4298706348ca69ff83b1082d9f951c1',
    'rpam/double-shearing/euler': '232d7272d250ee2f749ed0546299994ebac0aa3ceb0182d0320277be01966da0',
    'rpam/free-rotating/adaptive': 'e7f8b6b9e04e27728ef397e595452bc3f8e1a59c63ac538f68472458e2e90a03',
    'rpam/revised-double-shearing/adaptive': '7dc5a03c0ccf42bb039f20a373b16e0b3065b839a383c95615d902f6e60a1d2f',
    'rpam/revised-double-shearing/euler': '4adec78d5b203ea3bc740665258352104d942c753a743d9c75754a55a58290d1',
    'simple-shear/coaxial/adaptive': '24c486483b3d20b5df1c91bce1d78246f6e23bd97d76e75b730cc0e52cf91a6c',
    'simple-shear/cosserat/adaptive': '5542dc8d629b0dffe1e89d6df3a21ad71ad49f95516b51d03fe78a1cf3cb638f',
    'simple-shear/double-shearing/adaptive': 'b0bcb34081d149326eb00e685e327e34750f18465c9d91302855dde3ab50c57b',
    'simple-shear/double-shearing/euler': 'bfcc40da1a796aeed5ba0a1214ccd4618b9c95ceed732ac576721c2eed6a1393',
    'simple-shear/free-rotating/adaptive': '526da25055575cb500657ba4f06d2680c504e0f1e4e20ce9dbb2083f726b1609',
    'simple-shear/revised-double-shearing/adaptive': '16ceed8ceeb4bb19824ed93b1aa92c9c15e12d598ccbb801937f235dceeb34a0',
    'simple-shear/revised-double-shearing/euler': 'fb5f2e323a9e463f2e39ec07a1ec43061ac3e79318a32576876a64dacb072e2b',
    'table/double-shearing/adaptive': 'b7c629b37940c1d812d0e079f26ad95e1529e89008a449a456b388f302a06877',
    'table/double-shearing/euler': 'ae73548032467248a1d3542a65fe8f5ff82839d7f557f2c2cc48f02b646b801c',
}


def test_every_case_is_recorded(table_path):
    assert sorted(_cases(table_path)) == sorted(HASHES)


@pytest.mark.parametrize("case", sorted(HASHES))
def test_arrays_are_bit_for_bit_the_recorded(case, table_path):
    assert digest(_cases(table_path)[case]()) == HASHES[case]


def test_digest_sees_one_ulp():
    r = rpam.solve("double-shearing", phi=PHI, t_end=2.0)
    bumped = dataclasses.replace(r, theta_T=np.ma.array(np.nextafter(r.theta_T.data, np.inf),
                                                         mask=np.ma.getmaskarray(r.theta_T)))
    assert digest(bumped) != digest(r)


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "flow.csv")
        with open(path, "w") as fh:
            fh.write(TABLE)
        print("HASHES = {")
        for name, make in sorted(_cases(path).items()):
            print(f"    {name!r}: {digest(make())!r},")
        print("}")
