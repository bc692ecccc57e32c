"""The explorer in a notebook without network: its document's stylesheets name Panel's
Jupyter server extension when resources are inline (rpam_explorer/notebook.py), for the
models of the first render and those built later; online, Panel's default is kept."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "app"))
pn = pytest.importorskip("panel")
from bokeh.document import Document  # noqa: E402
from bokeh.models import ImportedStyleSheet  # noqa: E402
from rpam_explorer import Explorer  # noqa: E402
from rpam_explorer.patches.notebook import JUPYTER_DIST, ExplorerTabs  # noqa: E402


def _urls(doc):
    return {m.url for m in doc.models if isinstance(m, ImportedStyleSheet)}


@pytest.mark.parametrize("inline", [True, False])
def test_the_rendered_document_names_the_jupyter_server_when_inline(inline, monkeypatch):
    monkeypatch.setattr(pn.config, "inline", inline)
    ex = Explorer()
    tabs = ex.__panel__()
    assert isinstance(tabs, ExplorerTabs)
    doc = Document()
    doc.add_root(tabs._render_model(doc, None))  # as Panel renders a cell's value
    tabs.active = 2  # the lock map, built now
    urls = _urls(doc)
    assert len(urls) >= 8
    local = {u for u in urls if u.startswith(JUPYTER_DIST)}
    if inline:
        assert local == urls, sorted(urls - local)[:3]
        assert any("/css/alerts.css" in u for u in urls)
    else:
        assert not local
