"""Fitting, in the core: measured series read from CSV, and fitting and ranking the models on
them.

Imports numpy, scipy, numba and, of rpam, only ``rpam._solving`` (and ``rpam.__version__``).
"""
