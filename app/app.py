"""The rpam explorer, served with ``python -m app.serve`` (or ``panel serve app/app.py``).

Bokeh runs this script once per browser session, so each session gets its own Explorer;
nothing mutable lives at module level.
"""

import panel as pn

from rpam_explorer import Explorer, apply_nodelay
from rpam_explorer.closed import quiet_closed_connections, tolerate_detached_sessions
from rpam_explorer.offline import pin_local_resources

apply_nodelay()  # once per process (idempotent): TCP_NODELAY on the websockets, see nodelay.py
quiet_closed_connections()  # a browser leaving mid-update: one log line, see closed.py
tolerate_detached_sessions()  # ... also when its session is already gone, see closed.py
pin_local_resources()  # stylesheets from this server even when sessions open at once, see offline.py
pn.extension(notifications=False, design="native")
pn.config.throttled = False

Explorer().servable(title="rpam explorer")
