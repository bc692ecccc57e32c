"""Tests of rpam._analysis: measures of a solution, the calibration of h, the lock map, the element."""
