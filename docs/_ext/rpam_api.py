"""The API reference page, generated at build time from ``rpam.__all__``.

``docs/api.rst`` holds a title, a paragraph and the marker line ``RPAM-API-HERE``; when Sphinx
reads that page this extension replaces the marker with one section per private module that
defines public names (in the order the names first appear in ``rpam.__all__``), each with an
autosummary table and the autodoc entries below it. A name added to ``rpam.__all__`` therefore
appears on the next build with nothing to edit here; a name from a module not in ``TITLES``
gets a section titled by that module's docstring.

Nothing is written into the source tree (no autosummary stub files): the tables link to the
entries on the same page. The page is re-read on every build, so an incremental build sees a
changed ``__all__`` too.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import sys

from sphinx.pycode import ModuleAnalyzer

MARKER = "RPAM-API-HERE"
DOCNAME = "api"

#: Section titles of the modules behind ``rpam/__init__.py``.
TITLES = {
    "rpam": "The package",
    "rpam._solving.solve": "Solving",
    "rpam._solving.result": "Results and the CSV format",
    "rpam._solving.validate": "Limits and errors",
    "rpam._solving.models": "Models (the rotation rates of eq 16)",
    "rpam._solving.flows": "Flows",
    "rpam._solving.presets": "Presets",
    "rpam._analysis.measures": "Analysis of a solution",
    "rpam._analysis.calibrate": "Calibrating h (Fig 6)",
    "rpam._fitting.measured": "Measured data",
    "rpam._fitting.fit": "Fitting and comparing models",
    "rpam._teaching.reproduce": "Reproducing the paper",
    "rpam._analysis.lockmap": "The lock map (docs/theory.md)",
    "rpam._teaching.explore": "Exploration (what the explorer computes)",
    "rpam._analysis.element": "The element: deformation, stress, Mohr circles",
    "rpam._teaching.tours": "Guided tours",
    "rpam._plotting.animate": "Animation",
}


def _assigns(module: str, name: str) -> bool:
    """Whether ``module``'s source assigns ``name`` at its top level."""
    try:
        tree = ast.parse(inspect.getsource(sys.modules[module]))
    except (OSError, TypeError, SyntaxError, KeyError):
        return False
    for node in tree.body:
        targets = node.targets if isinstance(node, ast.Assign) else (
            [node.target] if isinstance(node, ast.AnnAssign) else [])
        if any(isinstance(t, ast.Name) and t.id == name for t in targets):
            return True
    return False


def _defining_module(name: str, obj) -> str:
    """The module a public name comes from (data have no ``__module__``: the module whose
    source assigns it, else one that documents it with a ``#:`` comment)."""
    mod = getattr(obj, "__module__", None) if (inspect.isclass(obj) or callable(obj)) else None
    if mod and mod.startswith("rpam"):
        return mod
    candidates = sorted(k for k, m in sys.modules.items()
                        if k.startswith("rpam.") and m is not None and getattr(m, name, None) is obj)
    for test in (lambda k: _assigns(k, name), lambda k: bool(_attr_doc(k, name))):
        for k in candidates:
            if test(k):
                return k
    return candidates[0] if candidates else "rpam"


def _attr_doc(module: str, name: str) -> list[str]:
    try:
        docs = ModuleAnalyzer.for_module(module).find_attr_docs()
    except Exception:  # a module without source (compiled, or built on the fly)
        return []
    return [line for line in docs.get(("", name), []) if line is not None]


def _module_title(module: str) -> str:
    if module in TITLES:
        return TITLES[module]
    doc = inspect.getdoc(sys.modules.get(module)) if module in sys.modules else None
    first = (doc or "").strip().split("\n\n")[0].replace("\n", " ").strip()
    return first.rstrip(".") or module


def _data_entry(name: str, obj, module: str) -> list[str]:
    lines = _attr_doc(module, name)
    if isinstance(obj, str):
        kind = f"``str``, ``{obj!r}``"
    elif isinstance(obj, (int, float)):
        kind = f"``{type(obj).__name__}``, ``{obj!r}``"
    else:
        try:
            size = f" of {len(obj)} entries"
        except TypeError:
            size = ""
        kind = f"``{type(obj).__name__}``{size}"
        if isinstance(obj, dict) or type(obj).__name__ == "mappingproxy":
            keys = ", ".join(f"``{k}``" for k in list(obj)[:12])
            kind += f": {keys}" + (", ..." if len(obj) > 12 else "")
    out = [f".. py:data:: {name}", "   :module: rpam", ""]
    if not lines and name == "__version__":
        lines = ["The version of the installed package."]
    for line in lines:
        out.append(f"   {line}" if line.strip() else "")
    out += ["", f"   {kind}.", ""]
    return out


def api_rst() -> str:
    rpam = importlib.import_module("rpam")
    groups: dict[str, list[str]] = {}
    for name in rpam.__all__:
        obj = getattr(rpam, name)
        groups.setdefault(_defining_module(name, obj), []).append(name)
    out: list[str] = []
    for module, names in groups.items():
        title = _module_title(module)
        out += [title, "-" * max(len(title), 4), "", f"Defined in ``{module}``.", ""]
        code = [n for n in names if inspect.isclass(getattr(rpam, n)) or callable(getattr(rpam, n))]
        data = [n for n in names if n not in code]
        if code:
            out += [".. autosummary::", ""] + [f"   {n}" for n in code] + [""]
        if data:
            out += [f"Data: {', '.join(f':py:data:`~rpam.{n}`' for n in data)}.", ""]
        for n in names:
            obj = getattr(rpam, n)
            if n in data:
                out += _data_entry(n, obj, module)
            elif inspect.isclass(obj) and issubclass(obj, BaseException):
                out += [f".. autoexception:: rpam.{n}", ""]
            elif inspect.isclass(obj):
                out += [f".. autoclass:: rpam.{n}", "   :members:", ""]
            else:
                out += [f".. autofunction:: rpam.{n}", ""]
    return "\n".join(out)


def _source_read(app, docname, source):
    if docname == DOCNAME and MARKER in source[0]:
        source[0] = source[0].replace(MARKER, api_rst())


def _always_reread(app, env, added, changed, removed):
    return [DOCNAME] if DOCNAME in env.found_docs else []


def _skip_tuple_fields(app, what, name, obj, skip, options):
    """A NamedTuple's fields carry the docstring "Alias for field number N": the class
    signature names them already, so they get no entries of their own."""
    if (getattr(obj, "__doc__", None) or "").startswith("Alias for field number"):
        return True
    return None


def setup(app):
    app.connect("source-read", _source_read)
    app.connect("autodoc-skip-member", _skip_tuple_fields)
    app.connect("env-get-outdated", _always_reread)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
