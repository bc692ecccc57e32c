"""Teaching support: what the explorer shows (``explore``), the guided tours of the paper's
figures (``tours``, with ``tours.toml``), and the reproduction of its Table 1 and figures
(``reproduce``).

Imports the core (``rpam._solving``, ``rpam._analysis.measures``, ``rpam._fitting``) and, inside the
functions that draw, the matplotlib extra (``rpam._plotting.figures``); never the CLI.
"""
