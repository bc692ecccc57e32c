"""``rpam explore [--port N] [--address A] [--exercises TOML] [--show]``: serve the explorer
in a browser (``--exercises``: a file of the teacher's own exercises, served beside rpam's,
as ``rpam exercises --file`` reads it; the environment's RPAM_EXERCISES_FILE).

The explorer is the package ``rpam_explorer`` (installed with rpam, from app/ in the
checkout) and needs the ``[app]`` extra (Panel, Bokeh, ...). Nothing of it is imported until
the command runs, so ``import rpam`` and the other subcommands never load Panel. It is served
by :func:`rpam_explorer.serving.main`, the one serve entry point (the settings, process
hooks and environment of ``python -m app.serve``), after the same re-exec with glibc's
malloc (:func:`rpam_explorer.serving.exec_with_allocator`).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys

#: The modules of the ``[app]`` extra the served explorer imports.
APP_MODULES = ("panel", "bokeh", "param", "holoviews", "matplotlib")
EXIT_USAGE = 2


def _port(text):
    try:
        value = int(text)
    except ValueError:
        value = None
    if value is None or not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"port = {text!r} is not allowed: an integer 1..65535")
    return value


def add_parser(sub):
    p = sub.add_parser(
        "explore",
        help="serve the interactive explorer (needs the [app] extra)",
        description="Serve the rpam explorer (Panel) and print the address to open. "
        "Settings not given here come from the environment (RPAM_PORT, RPAM_ADDRESS, "
        "RPAM_ALLOW_ORIGIN, RPAM_NUM_PROCS, ...: docs/deployment.md). "
        'Needs the app extra: pip install "rpam[app]".',
    )
    p.add_argument("--port", type=_port, default=None,
                   help="port to serve on, 1..65535 (default: RPAM_PORT, else 5006)")
    p.add_argument("--address", default=None,
                   help="address to bind (default: RPAM_ADDRESS, else 127.0.0.1)")
    p.add_argument("--exercises", metavar="TOML", default=None,
                   help="a TOML file of your own exercises (as rpam exercises --file reads it), whose "
                        "students' links the explorer then opens (default: RPAM_EXERCISES_FILE)")
    p.add_argument("--show", action="store_true", help="open the explorer in a web browser")
    p.set_defaults(run=run)


def missing_app_modules():
    """The modules of the [app] extra that cannot be found (none: the explorer can run)."""
    missing = []
    for name in APP_MODULES:
        try:
            found = importlib.util.find_spec(name) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            missing.append(name)
    return missing


def run(args):
    missing = missing_app_modules()
    if missing:
        print(f'rpam explore: error: the explorer needs the [app] extra ({", ".join(missing)} not '
              'installed): pip install "rpam[app]"', file=sys.stderr)
        return EXIT_USAGE
    from rpam_explorer import serving

    if sys.argv[1:2] == ["explore"]:  # the program is `rpam explore` (not a caller of rpam's main)
        serving.exec_with_allocator()  # once, before anything is served (see its docstring)
    if args.exercises is not None:  # checked by serving.main, as the environment's would be
        os.environ["RPAM_EXERCISES_FILE"] = os.path.abspath(args.exercises)
    extra = ["--show"] if args.show else []
    return serving.main(port=args.port, address=args.address, extra=extra, prefix="rpam explore: error")
