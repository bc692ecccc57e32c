"""The rpam explorer for ``panel serve app/app.py`` in a checkout; ``rpam explore`` and
``python -m app.serve`` serve the same session from rpam_explorer/app.py (in the package).

Bokeh runs this script once per browser session, so each session gets its own Explorer;
nothing mutable lives at module level. What it does is :func:`rpam_explorer.serving.session`
(the process hooks, the stylesheets from this server, Panel's settings, one Explorer).
"""

from rpam_explorer.serving import session

session()
