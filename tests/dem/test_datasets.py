"""The shipped DEM data set: format (rpam.read_measured reads each file, its loading rebuilds
the flow), provenance (YADE version, seed, wall time, the command) and that the command a file
names is the command of its run in rpam._dem.make_dataset.RUNS, with the metadata's values."""

import argparse
import shlex

import numpy as np
import pytest

import rpam
from rpam._dem import dataset_names, dataset_path, load_dataset
from rpam._dem.cli import add_arguments
from rpam._dem.make_dataset import RUNS, argv_of
from rpam._dem.run import DemOptions

NAMES = dataset_names()


def _parse(argv):
    p = argparse.ArgumentParser()
    add_arguments(p)
    return p.parse_args(argv)


def test_every_shipped_file_is_a_listed_run():
    assert set(NAMES) <= set(RUNS)


@pytest.mark.parametrize("name", NAMES)
def test_a_shipped_run(name):
    m = load_dataset(name)
    assert m.kind == "theta_T" and m.n >= 100
    assert np.all(np.isfinite(m.theta_T))
    meta = m.meta
    for key in ("dem_yade_version", "dem_seed", "dem_wall_s", "dem_particles", "dem_p0_kpa", "dem_friction_deg",
                "dem_inertial_number_mean", "dem_particle_steps_per_s", "command", "velgrad_check"):
        assert meta.get(key), key
    # the command recorded is the command of the run listed in make_dataset, and its flags are the metadata's
    cmd = shlex.split(meta["command"])
    assert cmd[:2] == ["rpam", "dem"]
    recorded, listed = _parse(cmd[2:]), _parse(argv_of(name))
    if listed.flow == "cyclic-simple-shear" and listed.shape is None:
        listed.shape = "triangle"  # the default, which the recorded command names
    assert vars(recorded) == vars(listed)
    opts = DemOptions(**{k: getattr(recorded, k) for k in DemOptions.__dataclass_fields__})
    assert str(opts.particles) == meta["dem_particles"] and str(opts.seed) == meta["dem_seed"]
    assert opts.packing == meta["dem_packing"] and str(opts.friction_deg) == meta["dem_friction_deg"]
    assert recorded.flow == m.loading["flow"]
    for k in ("A", "omega", "gamma_dot", "gamma_amplitude"):
        if getattr(recorded, k) is not None:
            assert m.loading[k] == getattr(recorded, k)
    assert float(meta["t_end_s"]) == recorded.t_end and int(meta["n_points"]) == recorded.n_points
    assert float(meta["dem_inertial_number_max"]) <= 1e-3  # quasi-static
    assert dataset_path(name).endswith(name + ".csv")


def test_an_unknown_name_is_one_line():
    with pytest.raises(rpam.ParameterError, match="a shipped DEM run"):
        load_dataset("no-such-run")
