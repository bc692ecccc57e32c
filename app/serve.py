"""Serve the rpam explorer: ``python -m app.serve`` from the repository root (or
``python app/serve.py``); see rpam_explorer/serving.py for the argv and the environment."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from rpam_explorer.serving import exec_with_allocator, main  # noqa: E402

if __name__ == "__main__":
    if sys.argv[1:]:  # its settings are the environment's: an argument would be ignored
        print(f"python -m app.serve: takes no arguments (given: {' '.join(sys.argv[1:])}); its "
              "settings are environment variables (RPAM_PORT, RPAM_ADDRESS, RPAM_ALLOW_ORIGIN, ...: "
              "docs/deployment.md), and `rpam explore --help` lists the options of the same server",
              file=sys.stderr)
        sys.exit(2)
    exec_with_allocator()  # once: glibc's malloc for Python's objects (see its docstring)
    sys.exit(main())
