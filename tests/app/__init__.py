"""The explorer's tests (app/rpam_explorer, imported from the checkout's app/ folder): the
session and its views here, the patches of Panel and Bokeh in patches/."""

import sys
from pathlib import Path

APP = Path(__file__).resolve().parents[2] / "app"
if str(APP) not in sys.path:
    sys.path.insert(0, str(APP))
