"""Tests of rpam._teaching: the explorer's computations, the guided tours, the reproduction."""
