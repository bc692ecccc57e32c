"""The layers of rpam/ and the directions they import in, read from the source (every import
statement, at the top or inside a function, parsed with ast), and the explorer's use of rpam
through its public names only.

The layers, lowest first (each subpackage's __init__ says the same):

- the core: ``_solving`` (numpy, scipy, numba; pandas/xarray in ``interop``), then
  ``_analysis`` and ``_fitting``, each on ``_solving`` only;
- ``_plotting``, the matplotlib extra, on the core;
- ``_teaching``, on the core and the plotting extra;
- ``_cli``, on everything (the explorer's package only in ``rpam._cli.explore``);
- ``_dem`` (rpam on a discrete-element assembly, issue 34), an add-on on rpam's public API
  only (``import rpam``), YADE run in its own process.

``rpam.__version__`` may be imported from anywhere. No layer imports panel, param, holoviews or
bokeh, and matplotlib and Pillow only in ``_plotting``.
"""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import rpam

RPAM = Path(rpam.__file__).resolve().parent
APP = RPAM.parent / "app"

CORE = {"_solving", "_analysis", "_fitting"}
#: The subpackages each layer may import (itself included).
MAY_IMPORT = {
    "_solving": {"_solving"},
    "_analysis": {"_solving", "_analysis"},
    "_fitting": {"_solving", "_fitting"},
    "_plotting": CORE | {"_plotting"},
    "_teaching": CORE | {"_plotting", "_teaching"},
    "_cli": CORE | {"_plotting", "_teaching", "_cli", "_dem"},
    "_dem": {"_dem"},
    "": CORE | {"_plotting", "_teaching", "_cli", "_dem"},  # rpam/__init__.py and __main__.py
}
#: Layers that use rpam through its public API (``import rpam``, public names only).
PUBLIC_API_USERS = {"_dem"}
#: Packages outside the standard library each layer may import.
THIRD_PARTY = {
    "_solving": {"numpy", "scipy", "numba", "pandas", "xarray"},
    "_analysis": {"numpy", "scipy", "numba"},
    "_fitting": {"numpy", "scipy", "numba"},
    "_plotting": {"numpy", "scipy", "matplotlib", "PIL"},
    "_teaching": {"numpy", "scipy", "segno"},  # segno: the QR codes of the exercise sheets
    "_cli": {"numpy", "rpam_explorer"},
    "_dem": {"numpy", "yade"},
    "": set(),
}
GUI = {"panel", "param", "holoviews", "bokeh"}


def _module_name(path):
    rel = path.relative_to(RPAM.parent).with_suffix("")
    parts = list(rel.parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts), parts[-1] == "__init__"


def imports_of(path, text=None):
    """(line, imported module, names) of every import in the file (or in ``text``, read as
    that file), relative ones resolved."""
    name, is_package = _module_name(path)
    package = name if is_package else name.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text("utf-8") if text is None else text)):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name, ()) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            names = tuple(a.name for a in node.names)
            if target == "rpam" or (node.level and not node.module):
                # "from . import x": x may be a module of that package
                for n in names:
                    sub = f"{target}.{n}"
                    out.append((node.lineno, sub if _is_module(sub) else target, (n,)))
            else:
                out.append((node.lineno, target, names))
    return out


def _is_module(dotted):
    p = RPAM.parent.joinpath(*dotted.split("."))
    return p.with_suffix(".py").is_file() or (p / "__init__.py").is_file()


def _layer(dotted):
    parts = dotted.split(".")
    return parts[1] if len(parts) > 1 and parts[0] == "rpam" and (RPAM / parts[1]).is_dir() else ""


MODULES = sorted(RPAM.rglob("*.py"))


@pytest.mark.parametrize("path", MODULES, ids=[str(p.relative_to(RPAM.parent)) for p in MODULES])
def test_each_module_imports_only_in_the_directions_of_its_layer(path):
    name, _ = _module_name(path)
    layer = _layer(name)
    assert layer in MAY_IMPORT, f"{name}: a module outside the layers (add its subpackage to MAY_IMPORT)"
    bad = []
    for line, target, names in imports_of(path):
        top = target.split(".")[0]
        where = f"{path.relative_to(RPAM.parent)}:{line} imports {target}"
        if top == "rpam":
            if target == "rpam":
                if layer in PUBLIC_API_USERS and set(names) <= set(rpam.__all__):
                    continue
                if set(names) != {"__version__"}:
                    bad.append(f"{where} ({', '.join(names)}): only __version__ comes from rpam itself")
            elif _layer(target) not in MAY_IMPORT[layer]:
                bad.append(f"{where}: layer {layer or 'rpam'} may import only {sorted(MAY_IMPORT[layer])}")
        elif top in GUI:
            bad.append(f"{where}: rpam never imports a GUI package")
        elif top not in sys.stdlib_module_names and top != "__future__" and top not in THIRD_PARTY[layer]:
            bad.append(f"{where}: layer {layer or 'rpam'} may import only {sorted(THIRD_PARTY[layer])} "
                       "outside the standard library")
        elif top == "rpam_explorer" and name != "rpam._cli.explore":
            bad.append(f"{where}: only rpam._cli.explore starts the explorer")
    assert not bad, "\n".join(bad)


def test_the_checker_sees_a_wrong_direction():
    """The parser finds imports inside functions and resolves relative ones."""
    text = ("def f():\n    from .._plotting.figures import save_png\n"
            "    from .. import __version__\n    from . import flows\n    import matplotlib.figure\n")
    found = [t for _, t, _ in imports_of(RPAM / "_solving" / "probe.py", text)]
    assert found == ["rpam._plotting.figures", "rpam", "rpam._solving.flows", "matplotlib.figure"]
    assert _layer(found[0]) not in MAY_IMPORT["_solving"]
    assert "matplotlib" not in THIRD_PARTY["_solving"]


def test_every_subpackage_says_what_it_is_and_may_import():
    for init in sorted(RPAM.glob("_*/__init__.py")):
        doc = ast.get_docstring(ast.parse(init.read_text("utf-8")))
        assert doc and "import" in doc.lower(), init
        assert init.parent.name in MAY_IMPORT, init


def test_importing_and_using_the_core_loads_no_matplotlib_and_no_gui():
    code = ("import sys, rpam\n"
            "rpam.solve('revised-double-shearing', phi=35, h=2.0, t_end=4.0)\n"
            "rpam.lock_map(n=5); rpam.where('double-shearing', phi=30)\n"
            "d = rpam.read_measured(rpam.solve('double-shearing', phi=35, t_end=4.0, n_points=21).to_csv())\n"
            "rpam.fit(d, 'double-shearing', free=('phi',), intervals=False)\n"
            "rpam.explore(models=['coaxial'])\n"
            "print(sorted(m.split('.')[0] for m in sys.modules if m.split('.')[0] in "
            "('matplotlib', 'PIL', 'panel', 'param', 'holoviews', 'bokeh', 'rpam_explorer')))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def _app_files():
    return sorted(p for p in APP.rglob("*.py") if "__pycache__" not in p.parts)


def private_rpam_uses(path):
    """Every use of a private rpam name in a file: ``import rpam._x``, ``from rpam._x import``,
    ``from rpam import _x`` (or any name not in rpam.__all__), and ``rpam._x`` attributes."""
    out = []
    for node in ast.walk(ast.parse(path.read_text("utf-8"))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.startswith("rpam._")]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module.startswith("rpam._"):
                out.append((node.lineno, node.module))
            elif node.module == "rpam":
                out += [(node.lineno, f"rpam.{a.name}") for a in node.names
                        if a.name not in rpam.__all__]
        elif (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
              and node.value.id == "rpam" and node.attr.startswith("_")
              and node.attr not in rpam.__all__):
            out.append((node.lineno, f"rpam.{node.attr}"))
    return out


def test_the_explorer_uses_only_rpams_public_names():
    files = _app_files()
    assert len(files) > 10
    bad = [f"{p.relative_to(APP.parent)}:{line} uses {name}"
           for p in files for line, name in private_rpam_uses(p)]
    assert not bad, "app/ imports private rpam names (make them public first):\n" + "\n".join(bad)


def test_the_private_name_check_can_fail(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text("import rpam\nimport rpam._solving.flows\nfrom rpam._analysis.element import x\n"
                     "from rpam import _solving, solve, not_public\nrpam._cli.main\nrpam.__version__\n")
    assert [n for _, n in private_rpam_uses(probe)] == [
        "rpam._solving.flows", "rpam._analysis.element", "rpam._solving", "rpam.not_public", "rpam._cli"]
