"""The DEM data set shipped with rpam (``rpam/_dem/data/*.csv``): small runs of ``rpam dem``,
each with its provenance in its metadata (the command, YADE's version, the seed, the wall time)."""

from __future__ import annotations

import os

import rpam

__all__ = ["dataset_names", "dataset_path", "load_dataset"]

DATA_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")


def dataset_names():
    """The names of the shipped runs (file names without .csv), sorted."""
    if not os.path.isdir(DATA_DIR):
        return []
    return sorted(f[:-4] for f in os.listdir(DATA_DIR) if f.endswith(".csv"))


def dataset_path(name):
    """The file of a shipped run; ParameterError naming the run and the names there are."""
    names = dataset_names()
    if name not in names:
        raise rpam.ParameterError("name", name, "a shipped DEM run: " + ", ".join(names))
    return os.path.join(DATA_DIR, name + ".csv")


def load_dataset(name, **kw):
    """A shipped run as :class:`rpam.Measured` (read by :func:`rpam.read_measured`)."""
    return rpam.read_measured(dataset_path(name), **kw)
