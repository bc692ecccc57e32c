"""``python -m rpam`` is the ``rpam`` command."""

import sys

from ._cli import main

sys.exit(main())
