"""The GIF worker: ``python gif_worker.py JOB.json`` in a process of its own (gif.py starts
it). It solves the job's models with rpam.solve (each with the settings its result in the
session recorded), writes their animation with rpam.animate
to the job's ``out`` and its progress ("k n") to the job's ``progress`` file. It imports only
rpam (and matplotlib/Pillow through rpam.animate), not the app.
"""

from __future__ import annotations

import json
import sys


def run(job):
    import rpam

    results = {m: rpam.solve(m, **kw) for m, kw in job["settings"].items()}

    def progress(k, n):
        with open(job["progress"], "w") as fh:
            fh.write(f"{k} {n}")

    rpam.animate(results, job["out"], fps=job["fps"], frames=job["frames"], size=tuple(job["size"]),
                 progress=progress)


if __name__ == "__main__":
    with open(sys.argv[1]) as fh:
        run(json.load(fh))
