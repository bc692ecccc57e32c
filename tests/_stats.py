"""Counters the fuzz tests fill and the test summary prints."""

FUZZ: dict = {}
