"""The ``rpam`` command line: ``main`` (the parser and the entry point) and one small module per
subcommand.

The top layer: may import every other subpackage (the plotting extra and the explorer only
inside the subcommands that need them). Nothing else in rpam imports it.
"""
