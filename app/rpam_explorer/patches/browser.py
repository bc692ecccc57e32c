"""A browser-side hook, sent with each session: Bokeh's inline style sheets skip rewrites
that do not change their text.

Bokeh 3.9 rewrites the text of a ``<style>`` element of its views on every repaint (the
position of each annotation, the CSS variables of each layout box) even when the text is
the same; the browser then recomputes styles, and Bokeh forces that recomputation many
times per repaint when it reads CSS variables while painting. We measured ~90 such
rewrites per slider change. The hook makes an unchanged rewrite a no-op: what is drawn is
the same, the browser's work per update is less (benchmarks/latency.py). If a later Bokeh
renames the module or the method, the hook does nothing.
"""

from bokeh.models import CustomJS

#: Marker the browser tests look for on the patched method.
MARK = "rpam_skips_unchanged"

SAME_TEXT_SKIP = f"""
const dom = (window.Bokeh && Bokeh.require) ? Bokeh.require("core/dom") : null;
const cls = dom ? dom.InlineStyleSheet : null;
if (cls && cls.prototype._update && !cls.prototype._update.{MARK}) {{
  const update = cls.prototype._update;
  const skip = function (css) {{
    if (this.el.textContent !== css) update.call(this, css);
  }};
  skip.{MARK} = true;
  cls.prototype._update = skip;
}}
"""


def install(doc):
    """Send the hook with ``doc`` (runs in the browser once the document is ready); nothing
    where the patch is not in use (patches.active("browser"))."""
    from . import active

    if not active("browser"):
        return
    doc.js_on_event("document_ready", CustomJS(code=SAME_TEXT_SKIP))
