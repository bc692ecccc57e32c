"""The rpam explorer, served with ``python -m app.serve`` (or ``panel serve app/app.py``).

Bokeh runs this script once per browser session, so each session gets its own Explorer;
nothing mutable lives at module level.
"""

import panel as pn

from rpam_explorer import Explorer
from rpam_explorer.offline import pin_local_resources
from rpam_explorer.serving import process_hooks

process_hooks()  # once per process (idempotent): TCP_NODELAY, closed-socket logging, see serving.py
pin_local_resources()  # stylesheets from this server even when sessions open at once, see offline.py
pn.extension("filedropper", notifications=False, design="native")  # FilePond (the table upload), from this server
pn.config.throttled = False

Explorer().servable(title="rpam explorer")
