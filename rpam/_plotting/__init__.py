"""The matplotlib extra (``pip install rpam[plot]``): static figures of results, Table 1, the
calibration, the lock map and a fit, and the animation of the element.

matplotlib (and Pillow) are imported only inside the functions that draw, so ``import rpam``
never loads them. Imports the core (``rpam._solving``, ``rpam._analysis.measures``, ``rpam._fitting``);
never the teaching support or the CLI.
"""
