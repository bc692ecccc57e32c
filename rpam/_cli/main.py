"""The ``rpam`` command line.

Each subcommand is a small module with ``add_parser(subparsers)`` and ``run(args)``;
``COMMANDS`` lists them. Errors in the input print one line naming the parameter
and exit with status 2; nothing half-written is left under an output name.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import math
import os
import signal
import sys

from .. import __version__
from .._solving.validate import ParameterError

#: Subcommand modules, in the order ``--help`` lists them.
COMMANDS = ["rpam._cli.solve", "rpam._cli.calibrate", "rpam._cli.reproduce", "rpam._cli.lockmap", "rpam._cli.animate",
            "rpam._cli.explore", "rpam._cli.fit", "rpam._cli.exercises",
            "rpam._dem.cli"]

EXIT_USAGE = 2
EXIT_IO = 74  # EX_IOERR
EXIT_INTERRUPTED = 130


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, as for every other bad input
        self.exit(EXIT_USAGE, f"rpam: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="rpam",
        description="Rotation of Principal Axes Method (Jiang & Harris): principal stress "
        "rotation of double-shearing type models under a rotating strain-rate field. "
        "Angles in degrees, times in seconds.",
    )
    parser.add_argument("--version", action="version", version=f"rpam {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(name).add_parser(sub)
    return parser


def fmt_default(x):
    """A default for --help: pi multiples as such."""
    if isinstance(x, float):
        for k in (0.02, 0.04, 0.1):
            if math.isclose(x, k * math.pi):
                return f"{k:g}*pi = {x:.6g}"
    return str(x)


def main(argv=None) -> int:
    """Entry point of the ``rpam`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except ParameterError as exc:
        print(f"rpam: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:
        # the reader (e.g. `head`) went away: quiet exit, as other Unix tools do
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except OSError:
            pass
        return 128 + signal.SIGPIPE
    except KeyboardInterrupt:
        print("rpam: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as exc:
        where = f" {exc.filename!r}" if exc.filename else ""
        reason = exc.strerror or errno.errorcode.get(exc.errno or 0, str(exc))
        print(f"rpam: error: cannot write{where}: {reason}", file=sys.stderr)
        return EXIT_IO


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
