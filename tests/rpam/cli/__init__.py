"""Tests of rpam._cli: the rpam command line."""
