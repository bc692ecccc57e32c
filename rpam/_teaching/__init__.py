"""Teaching support: what the explorer shows (``explore``), the guided tours of the paper's
figures (``tours``, with ``tours.toml``), the exercises a teacher hands out and rpam checks
(``exercises``, with ``exercises.toml``: per-student variants, their answers and the printable
sheets), and the reproduction of its Table 1 and figures (``reproduce``).

Imports the core (``rpam._solving``, ``rpam._analysis``, ``rpam._fitting``) and, inside the
functions that draw, the matplotlib extra (``rpam._plotting.figures``) and segno (the sheets'
QR codes); never the CLI.
"""
