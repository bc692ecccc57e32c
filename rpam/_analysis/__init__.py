"""Analysis, in the core: measures of a solution (the averaged i, the response classifier),
the calibration of h, the dimensionless lock map and its compiled kernels, and the soil
element (its deformation, stress state, slip lines and Mohr circles).

Imports numpy, scipy, numba and, of rpam, only ``rpam._solving`` (and ``rpam.__version__``).
"""
