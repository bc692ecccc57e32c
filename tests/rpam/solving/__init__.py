"""Tests of rpam._solving: flows, models, integrators and kernels, solve and its results."""
