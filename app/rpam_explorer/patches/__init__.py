"""Every patch of Panel and Bokeh the explorer makes: the modules here replace or wrap
private functions of those libraries (a last resort, each for a measured cost or a
correctness fix)."""
