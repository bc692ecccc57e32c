"""Tests of rpam._fitting: measured series and fitting."""
