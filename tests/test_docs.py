"""The documentation site builds offline with warnings as errors (the README's command),
its API page has an entry for every name in ``rpam.__all__``, the example notebooks are
rendered, and no page loads anything from the network."""

from __future__ import annotations

import pathlib
import re
import subprocess
import sys

import pytest

import rpam

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
#: The one build command, as the README's "Documentation" section names it.
COMMAND = "python -m sphinx -W --keep-going -b html docs docs/_build/html"


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """Build the site once into a temporary folder (myst-nb also writes jupyter_execute/
    beside it), from the repository root as the README's command runs."""
    out = tmp_path_factory.mktemp("docs") / "html"
    before = {p for p in DOCS.rglob("*") if "__pycache__" not in p.parts}
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "docs", str(out)],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )
    assert proc.returncode == 0, f"the docs build failed:\n{proc.stderr[-6000:]}"
    assert "WARNING" not in proc.stderr and "ERROR" not in proc.stderr, proc.stderr[-6000:]
    made = {p for p in DOCS.rglob("*") if "__pycache__" not in p.parts} - before
    assert not made, f"the build wrote into docs/: {sorted(map(str, made))[:10]}"
    return out


def test_readme_names_the_build_command():
    assert COMMAND in (ROOT / "README.md").read_text()


def test_api_page_lists_all(site):
    html = (site / "api.html").read_text()
    missing = [n for n in rpam.__all__ if f'id="rpam.{n}"' not in html]
    assert not missing, f"API page has no entry for {missing}"


def test_examples_rendered(site):
    notebooks = sorted((DOCS / "examples").glob("*.ipynb"))
    assert notebooks
    index = (site / "examples" / "index.html").read_text()
    for nb in notebooks:
        page = site / "examples" / f"{nb.stem}.html"
        assert page.exists(), f"{nb.name} was not rendered"
        html = page.read_text()
        assert re.search(r'<img[^>]+src="[^"]*_images/', html), f"{page.name}: no figure shown"
        assert f'href="{nb.stem}.html"' in index, f"examples/index.html does not link {nb.stem}"


def test_pages_rendered(site):
    for page in ("index", "guide/installation", "guide/explorer", "guide/cli", "guide/csv",
                 "theory", "element", "deployment", "reproduction"):
        assert (site / f"{page}.html").exists(), page
    # REPRODUCTION.md stays at the top level and is included, with its figures
    repro = (site / "reproduction.html").read_text()
    assert "φ ≈ 22.6°" in repro
    assert len(re.findall(r'<img[^>]+src="_images/fig', repro)) >= 8


def test_offline(site):
    """No page loads a script, stylesheet, image or font from another host (and no MathJax,
    which would come from a CDN)."""
    remote = re.compile(r'<(script|link|img|iframe|source)\b[^>]*\b(src|href)="(https?:)?//', re.I)
    for page in site.rglob("*.html"):
        html = page.read_text()
        assert not remote.search(html), f"{page.relative_to(site)} loads {remote.search(html).group(0)}"
        assert "mathjax" not in html.lower(), f"{page.relative_to(site)} loads MathJax"
    for css in site.rglob("*.css"):
        assert not re.search(r"url\(\s*['\"]?(https?:)?//", css.read_text()), css.name
