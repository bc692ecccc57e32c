"""rpam on a granular assembly: any rpam flow imposed on a periodic discrete-element cell of
frictional spheres with YADE, and the assembly's principal stress axes recorded as rpam's
measured-data CSV (``rpam dem``; issue 34).

YADE is optional and runs in its own process and Python (Debian's ``yade`` package):
``rpam._dem.run`` writes a job file, launches ``yade -n -x yade_driver.py JOB`` and
post-processes the raw file YADE writes (``rpam._dem.post``). Nothing here imports YADE;
``yade_driver.py`` is the only file that runs inside it, and it does not import rpam.
Only rpam's public names are used (``import rpam``).
"""

from .run import DEFAULTS, DemOptions, YadeMissing, find_yade, run_dem  # noqa: F401
from .post import check_velgrad, postprocess, theta_T_of_stress  # noqa: F401
from .datasets import dataset_names, load_dataset, dataset_path  # noqa: F401

__all__ = ["DEFAULTS", "DemOptions", "YadeMissing", "find_yade", "run_dem", "check_velgrad",
           "postprocess", "theta_T_of_stress", "dataset_names", "load_dataset", "dataset_path"]
