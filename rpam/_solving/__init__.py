"""The solver, the base of the core: flows, models, integrators and their compiled kernels,
the entry points :func:`rpam.solve` and :func:`rpam.solve_batch`, their results and CSV format,
validation of every public input, and the paper's set-ups (``presets.toml``).

Imports numpy, scipy and numba (pandas and xarray lazily, in ``interop``), and of rpam only
this subpackage and ``rpam.__version__``. Every other layer builds on it.
"""
