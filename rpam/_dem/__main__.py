"""``python -m rpam._dem ARGS``: the ``rpam dem`` command before it is registered in ``rpam``."""

import sys

from .cli import main

sys.exit(main())
