"""Write constraints.txt: the explorer's dependency closure, pinned, as a fresh install resolves it.

    python tools/lock.py                                   # from the package index
    python tools/lock.py --no-index --find-links WHEELS    # offline, from a folder of wheels

Makes a fresh virtual environment in a temporary folder (with the Python that runs this
script), installs into it rpam's dependencies and the extras a deployment installs (``[app]``,
and ``[postgres]`` for a class's answers in PostgreSQL) as pyproject.toml lists them (open
ranges; rpam itself is not built or pinned), and writes ``pip freeze`` of it, under
a header saying how it was made, to constraints.txt at the top of the checkout (``-o`` for
another file). Any other argument goes to that ``pip install`` as it is: ``-c constraints.txt``
keeps every version already locked and adds only what is new.

After a new lock: run the tests that tests/app/patches/test_lock.py names for each Panel and Bokeh
patch, and add the new versions to its ``checked_on`` in app/rpam_explorer/patches/__init__.py.
"""

from __future__ import annotations

import argparse
import platform
import subprocess
import sys
import tempfile
import tomllib
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "constraints.txt"
#: The extras a deployment installs: the explorer, and PostgreSQL for the class's answers.
EXTRAS = ("app", "postgres")

HEADER = """\
# The explorer's dependencies (rpam's and its {extras} extras', and all they pull in), locked:
# the versions the served app, its Panel and Bokeh patches (the registry
# app/rpam_explorer/patches/__init__.py, checked by tests/app/patches/test_lock.py) and the test suite run on.
# pyproject.toml keeps the library's ranges open; deployments install with this file:
#   pip install -c constraints.txt "rpam[app]"      (the Dockerfile, the README, tests/run.sh)
#   pip install -c constraints.txt "rpam[app,postgres]"      (the class's answers in PostgreSQL)
# Made by one command, never by hand:
#   python tools/lock.py          (offline: python tools/lock.py --no-index --find-links WHEELS)
# a fresh virtual environment, pip install of pyproject's dependencies and {extras}, pip freeze.
# Resolved with Python {python} on {system} {machine}.
"""


def requirements(pyproject=ROOT / "pyproject.toml", extras=EXTRAS):
    """rpam's dependencies and those of ``extras``, as pyproject.toml lists them."""
    project = tomllib.loads(Path(pyproject).read_text())["project"]
    return list(project["dependencies"]) + [r for e in extras for r in project["optional-dependencies"][e]]


def lock(pip_args=(), extras=EXTRAS):
    """The ``pip freeze`` lines of a fresh environment holding rpam's dependencies and ``extras``."""
    with tempfile.TemporaryDirectory(prefix="rpam-lock-") as tmp:
        env_dir = Path(tmp) / "venv"
        venv.EnvBuilder(with_pip=True).create(env_dir)
        py = env_dir / "bin" / "python"
        pip = [str(py), "-m", "pip", "--disable-pip-version-check"]
        subprocess.run([*pip, "install", "--quiet", *pip_args, *requirements(extras=extras)], check=True)
        frozen = subprocess.run([*pip, "freeze"], check=True, capture_output=True, text=True).stdout
    return sorted((ln for ln in frozen.splitlines() if ln.strip()), key=str.lower)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("-o", "--output", type=Path, default=OUT, help=f"file to write (default: {OUT.name})")
    args, pip_args = parser.parse_known_args(argv)
    try:
        lines = lock(pip_args)
    except subprocess.CalledProcessError as exc:
        print(f"tools/lock.py: error: {' '.join(map(str, exc.cmd[:5]))} ... exited {exc.returncode}",
              file=sys.stderr)
        return 1
    header = HEADER.format(extras=" and ".join(f"[{e}]" for e in EXTRAS), python=platform.python_version(), system=platform.system(),
                           machine=platform.machine())
    tmp = args.output.with_name(args.output.name + ".tmp")
    tmp.write_text(header + "\n".join(lines) + "\n")
    tmp.replace(args.output)
    print(f"tools/lock.py: {len(lines)} pins written to {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
