"""The explorer's patches installed once per process before any session, for a plain
``panel serve app/app.py --setup app/rpam_explorer/serving/setup.py`` (Panel runs a --setup
script once, before the server starts). ``rpam explore`` and ``python -m app.serve`` install
them themselves (serving.main); without either, the first session installs them."""

from rpam_explorer.serving import process_hooks

process_hooks()
