"""The example notebooks of docs/examples/: each one runs from a clean kernel without an
error, its stored outputs (which the documentation shows) are complete and small, and the
numbers it exists to show come out, both in the stored outputs and in a fresh run.

A notebook added to docs/examples/ is picked up by the glob; give it entries in EXPECTED
for the numbers it shows. ``python docs/examples/_execute.py`` refreshes the stored outputs.
"""

from __future__ import annotations

import pathlib
import re

import nbformat
import pytest
from nbclient import NotebookClient

ROOT = pathlib.Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "docs" / "examples"
NOTEBOOKS = sorted(EXAMPLES.glob("*.ipynb"))
#: Largest stored notebook [bytes]: the figures are PNGs at modest resolution.
MAX_BYTES = 300_000
#: Per notebook, lines its outputs must contain (regular expressions): the claims it shows,
#: with the numbers of docs/theory.md and REPRODUCTION.md.
EXPECTED = {
    "quickstart.ipynb": [
        r"mean i over 120-720 deg: -23\.73 deg",           # Fig 4a, section 4.6's window
        r"theta_T identical: True",                         # the CSV round trip is exact
        r"double-shearing: slipping",
        r"revised-double-shearing: locked",
    ],
    "fig2b-threshold.ipynb": [
        r"phi =\s+20 deg: locked\s+mean i =\s+-120\.4 deg",  # REPRODUCTION.md, Fig 2b
        r"phi =\s+30 deg: slipping",
        r"a_c\(b\) = 1\.04048",
        r"phi <= 22\.61 deg",                               # the threshold, docs/theory.md 3
        r"phi = 22\.5 deg: .*where: locked, 400 s solve: locked",
        r"phi = 22\.7 deg: .*rho = 0\.091, where: slipping, 400 s solve: slipping",
        r"chi =  5 deg: locked for phi <= 27\.52 deg",      # docs/theory.md 5
        r"chi = 10 deg: locked for phi <= 32\.25 deg",
    ],
    "calibrating-h.ipynb": [
        r"h = 1\.9279, within \+/- 1 deg for 1\.8770 <= h <= 1\.9841",  # README, rpam calibrate
        r"i =\s+-10 deg: h / sin\(phi\) = 7\.304",          # docs/theory.md 3, Fig 6
        r"i =\s+-20 deg: h / sin\(phi\) = 3\.969",
        r"i =\s+-30 deg: h / sin\(phi\) = 2\.991",
        r"i_target = -60(\.0)? is not allowed",
    ],
    "element-view.ipynb": [
        r"radius = 0\.5736 p \(sin 35 deg = 0\.5736\)",     # stress circle: radius p sin(phi)
        r"strain-rate circle radius \[1/s\]: 0\.125664 to 0\.125664 \(A = 0\.125664\)",  # eq 13
    ],
    "holoviews.ipynb": [                                   # the HoloViews face draws rpam's arrays
        r"theta_T drawn == r\.theta_T: True",
        r"band == free-rotating theta_T_lower/upper: True",
        r"bounds of i: -17\.5000 to 17\.5000 deg",           # -phi/2 .. phi/2 at phi = 35
        r"h = 2 drawn == family\[2\]\.i: True",
    ],
    "dem.ipynb": [                                         # docs/dem.md: the shipped runs ranked
        r"1\s+revised-double-shearing\s+h = 26 ",              # rpam-dense-a0.4 ranked first
        r"lag-1 autocorrelation of the revised fit's residuals: 0\.88",
        r"errors = AR\(1\) with rho = 0\.890 for every model",     # docs/fitting.md: correlated residuals
        r"revised, AR\(1\):\s+h = 26 interval = \[9\.38253, inf\) \(upper open\)",
        r"rpam-loose-a0\.1\s+auto\s+-> ar1\s+first: revised-double-shearing\s+h = 8\.3 ",
    ],
}


def _text(nb) -> str:
    """Every text output of a notebook (streams, plain-text results, error messages)."""
    out = []
    for cell in nb.cells:
        for o in cell.get("outputs", []):
            if o.output_type == "stream":
                out.append(o.text)
            elif o.output_type in ("execute_result", "display_data"):
                out.append(o.data.get("text/plain", ""))
            elif o.output_type == "error":
                out.append(f"{o.ename}: {o.evalue}")
    return "\n".join(out)


def _check_expected(name, text, where):
    missing = [p for p in EXPECTED.get(name, []) if not re.search(p, text)]
    assert not missing, f"{name} ({where}): no output matches {missing}"


def test_notebooks_found():
    names = {p.name for p in NOTEBOOKS}
    assert {"quickstart.ipynb", "fig2b-threshold.ipynb", "calibrating-h.ipynb",
            "element-view.ipynb"} <= names
    assert set(EXPECTED) <= names, f"EXPECTED names notebooks that are gone: {set(EXPECTED) - names}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_stored_outputs(path):
    """What the documentation shows: every code cell executed, in order, without an error,
    at least one figure, and a file small enough to keep in git."""
    size = path.stat().st_size
    assert size < MAX_BYTES, f"{path.name} is {size} bytes (at most {MAX_BYTES}): smaller figures"
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    counts = [c.execution_count for c in code]
    assert counts == list(range(1, len(code) + 1)), (
        f"{path.name}: stored outputs are not from one run top to bottom ({counts}); "
        "run python docs/examples/_execute.py")
    assert not [o for c in code for o in c.outputs if o.output_type == "error"]
    assert any("image/png" in o.get("data", {}) for c in code for o in c.outputs)
    _check_expected(path.name, _text(nb), "stored outputs")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_executes(path, tmp_path):
    """A fresh kernel runs the notebook top to bottom (any error fails the test, with the
    cell and its traceback), in an empty folder so that nothing is written into the tree."""
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(nb, timeout=300, kernel_name="python3", record_timing=False,
                            resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    _check_expected(path.name, _text(nb), "fresh run")
