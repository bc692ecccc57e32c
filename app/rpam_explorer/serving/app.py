"""The served script of the rpam explorer (serving.APP): ``rpam explore`` and
``python -m app.serve`` serve this file, installed with the package.

Bokeh runs it once per browser session, so each session gets its own Explorer; nothing
mutable lives at module level. What it does is :func:`rpam_explorer.serving.session`.
"""

from rpam_explorer.serving import session

session()
