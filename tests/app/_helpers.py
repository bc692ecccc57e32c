"""Helpers shared by the explorer's tests: a session opened in a document and its JSON with
ids numbered, a curve's plotted values, the text of an HTML pane, Panel classes made without
arguments."""

import re

import numpy as np
import pytest

pytest.importorskip("panel")
from rpam_explorer import Explorer  # noqa: E402


def ys(ex, model, k=0, plot="theta"):
    src = (ex.figures.src_theta if plot == "theta" else ex.figures.src_i)[model]
    return np.asarray(src.data["ys"][k], dtype=float)


def drawn(x, y):
    """What the plots draw of the curve ``(x, y)``: the samples thinning.py keeps (the
    CSV, the readouts and the fit have them all)."""
    from rpam_explorer.views.thinning import thin

    return thin(np.asarray(x, dtype=float), np.ma.filled(np.ma.asarray(y, dtype=float), np.nan))


def _text_of(html_text):
    """The text of an HTML fragment, one entry per paragraph or list item."""
    from html.parser import HTMLParser

    out = []

    class P(HTMLParser):
        def handle_starttag(self, tag, attrs):
            if tag in ("p", "li"):
                out.append("")

        def handle_data(self, data):
            out[-1] += data

    P().feed(html_text)
    return out


def _opened():
    from bokeh.document import Document

    ex = Explorer()
    doc = Document()
    doc.add_root(ex.__panel__().get_root(doc))
    return ex, doc


def _document_json(doc=None):
    import json
    import re

    if doc is None:
        ex, doc = _opened()
    text = json.dumps(doc.to_json(deferred=False), sort_keys=True)  # binary buffers inline
    ids = {}  # Bokeh's ids count up per process: number them in order of appearance
    text = re.sub(r'"(?:__ref:)?p\d+"', lambda m: ids.setdefault(m.group(0), f'"id{len(ids)}"'), text)
    text = re.sub(r"\b\d{12,}\b", "<python id>", text)  # Panel's link code names objects by id()
    return re.sub(r'"name": "([A-Za-z]+)\d{5}"', r'"name": "\1#"', text)  # Panel's counted names


def _made_without_arguments(base, keep=lambda cls: True):
    """One object of each subclass of ``base`` (at any depth) that ``keep`` takes and that
    can be made without arguments (abstract classes and those that need some are left out)."""
    import warnings

    def subclasses(cls):
        for sub in cls.__subclasses__():
            yield sub
            yield from subclasses(sub)

    objects = []
    for cls in dict.fromkeys(subclasses(base)):
        if not keep(cls):
            continue
        try:
            with warnings.catch_warnings():  # deprecated classes say so when made
                warnings.simplefilter("ignore")
                objects.append(cls())
        except Exception:  # abstract, or needs arguments
            continue
    return objects
