"""Sphinx configuration of rpam's documentation site.

Build (offline, warnings as errors; the README's "Documentation" section):

    python -m sphinx -W --keep-going -b html docs docs/_build/html

The notebooks in examples/ are rendered with the outputs stored in them (myst-nb, no
execution here: tests/test_notebooks.py executes them). The API page is generated from
``rpam.__all__`` by _ext/rpam_api.py. Nothing is fetched from the network: no intersphinx,
no remote fonts, scripts or images.
"""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "_ext"))

import rpam  # noqa: E402

project = "rpam"
author = "rpam developers"
copyright = "rpam developers, BSD 3-Clause"
version = release = rpam.__version__

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",
    "rpam_api",
]

root_doc = "index"
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = ["_build", "_ext", "**.ipynb_checkpoints", "jupyter_execute", "figures/README*"]

# --- MyST and the notebooks -----------------------------------------------------------------
myst_heading_anchors = 3            # theory.md#3-the-papers-thresholds and the like
myst_enable_extensions = ["colon_fence"]
nb_execution_mode = "off"           # the stored outputs are shown; the tests execute them
nb_merge_streams = True

# --- API reference ---------------------------------------------------------------------------
autosummary_generate = False        # the tables link to entries on the same page
autodoc_typehints = "none"          # the numpydoc sections carry the types and units
autodoc_member_order = "bysource"
autodoc_default_options = {"exclude-members": "__init__, __new__"}
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

# --- HTML ------------------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = f"rpam {release}"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "header_links_before_dropdown": 7,
    "icon_links": [],
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
}
html_show_sourcelink = False
# the left sidebar only where a section has pages of its own (guide/, examples/)
html_sidebars = {doc: [] for doc in ("index", "reproduction", "theory", "element", "deployment", "api")}
html_copy_source = False
html_last_updated_fmt = None
