"""Execute the example notebooks in place, so that the outputs the documentation shows are
current:

    python docs/examples/_execute.py                 # every notebook here
    python docs/examples/_execute.py quickstart.ipynb

Cells tagged ``live-output`` (the inline explorer) are run but stored without their output:
a live widget needs a kernel, and its document would make the file large. Each runs from a clean kernel in this folder, as tests/test_notebooks.py runs it (that test
only checks; it writes nothing). Timings are not recorded and the output metadata is kept
small, so that re-running an unchanged notebook changes little in git.
"""

import pathlib
import sys

import nbformat
from nbclient import NotebookClient

HERE = pathlib.Path(__file__).resolve().parent


def execute(path: pathlib.Path) -> nbformat.NotebookNode:
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=300, kernel_name="python3", record_timing=False,
                   resources={"metadata": {"path": str(path.parent)}}).execute()
    nb.metadata.pop("widgets", None)
    for cell in nb.cells:  # a live widget (the inline explorer) is not kept: it needs a kernel
        if "live-output" in cell.get("metadata", {}).get("tags", []):
            cell.outputs = []
    nb.metadata["kernelspec"] = {"display_name": "Python 3", "language": "python", "name": "python3"}
    nb.metadata["language_info"] = {"name": "python"}
    return nb


def main(argv):
    paths = [HERE / a for a in argv] or sorted(HERE.glob("*.ipynb"))
    for path in paths:
        nb = execute(path)
        nbformat.write(nb, path)
        print(f"{path.name}: {path.stat().st_size / 1024:.0f} KiB")


if __name__ == "__main__":
    main(sys.argv[1:])
