"""Tests of rpam._plotting: the static figures, their PNG writer and the animation."""
