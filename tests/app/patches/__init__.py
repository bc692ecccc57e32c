"""Tests of the patches of Panel and Bokeh (app/rpam_explorer/patches): each against the
library's own behaviour."""
