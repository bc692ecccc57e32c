"""Make the shipped DEM data set (``rpam/_dem/data/*.csv``): ``python -m rpam._dem.make_dataset
[NAME ...]`` runs each listed run of :data:`RUNS` in turn (one YADE job at a time, one core) in
the data folder. Each file's ``command`` metadata line is the ``rpam dem`` command of its run
(tests/dem/test_datasets.py checks that it is the one listed here and that its flags are the
metadata's)."""

from __future__ import annotations

import os
import shlex
import sys

from .cli import main as dem_main
from .datasets import DATA_DIR

_RPAM = "--A 0.12566370614359174 --omega 0.3141592653589793"  # A/omega = 0.4 (section 4's field)
_RPAM_SLOW = "--A 0.031415926535897934 --omega 0.3141592653589793"  # A/omega = 0.1
_COMMON = "--t-end 10.0 --n-points 201 --particles 300 --inertial-number 0.0008"

#: name -> the arguments of ``rpam dem`` (the output is NAME.csv in the data folder).
RUNS = {
    "rpam-dense-a0.4": f"rpam {_RPAM} {_COMMON} --seed 1",
    "rpam-loose-a0.4": f"rpam {_RPAM} {_COMMON} --packing loose --seed 1",
    "rpam-dense-a0.1": f"rpam {_RPAM_SLOW} {_COMMON} --seed 2",
    "rpam-loose-a0.1": f"rpam {_RPAM_SLOW} {_COMMON} --packing loose --seed 2",
    "simple-shear-dense": f"simple-shear --gamma-dot 0.1 {_COMMON} --seed 3",
    "cyclic-dense": f"cyclic-simple-shear --gamma-dot 0.1 --gamma-amplitude 0.05 {_COMMON} --seed 4",
}


def argv_of(name):
    """The argument list of a run (``--out NAME.csv`` appended)."""
    return shlex.split(RUNS[name]) + ["--out", name + ".csv"]


def main(names=None):
    names = list(names or RUNS)
    here = os.getcwd()
    os.makedirs(DATA_DIR, exist_ok=True)
    os.chdir(DATA_DIR)
    try:
        for name in names:
            print(f"== {name}: rpam dem {' '.join(argv_of(name))}", file=sys.stderr, flush=True)
            rc = dem_main(argv_of(name))
            if rc:
                return rc
    finally:
        os.chdir(here)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
