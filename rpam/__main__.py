"""``python -m rpam`` is the ``rpam`` command."""

import sys

from ._cli.main import main

sys.exit(main())
