"""rpam: the Rotation of Principal Axes Method of Jiang & Harris.

A designed planar isochoric flow turns the principal strain-rate axes at a steady
rate (theta_D = pi/4 - omega t); each double-shearing type model predicts how the
principal stress axes theta_T(t) follow, and i = theta_D - theta_T measures the
non-coaxiality. Angles are degrees at every public boundary, radians inside.

The whole public surface is listed in ``__all__``, built here from the ``__all__`` of the
modules below (each module's ``__all__`` is its part of the public API, written there once;
what a module lends only to other modules of rpam is not in it). The layers and what each
may import are in the docstrings of the subpackages and checked by tests/rpam/test_layers.py.
"""

__version__ = "0.1.0"

from ._solving.solve import *  # noqa: F403
from ._solving.result import *  # noqa: F403
from ._solving.validate import *  # noqa: F403
from ._solving.models import *  # noqa: F403
from ._solving.flows import *  # noqa: F403
from ._solving.presets import *  # noqa: F403
from ._analysis.measures import *  # noqa: F403
from ._analysis.calibrate import *  # noqa: F403
from ._fitting.measured import *  # noqa: F403
from ._fitting.fit import *  # noqa: F403
from ._teaching.reproduce import *  # noqa: F403
from ._analysis.lockmap import *  # noqa: F403
from ._teaching.explore import *  # noqa: F403
from ._analysis.element import *  # noqa: F403
from ._teaching.tours import *  # noqa: F403
from ._teaching.exercises import *  # noqa: F403
from ._plotting.animate import *  # noqa: F403
from ._dem.datasets import *  # noqa: F403
from ._dem.run import *  # noqa: F403

from . import _analysis, _dem, _fitting, _plotting, _solving, _teaching  # noqa: E402

#: The modules whose ``__all__`` make up rpam's, in the order of the API reference.
_PUBLIC_MODULES = (
    _solving.solve,
    _solving.result,
    _solving.validate,
    _solving.models,
    _solving.flows,
    _solving.presets,
    _analysis.measures,
    _analysis.calibrate,
    _fitting.measured,
    _fitting.fit,
    _teaching.reproduce,
    _analysis.lockmap,
    _teaching.explore,
    _analysis.element,
    _teaching.tours,
    _teaching.exercises,
    _plotting.animate,
    _dem.datasets,
    _dem.run,
)

__all__ = ["__version__", *(name for module in _PUBLIC_MODULES for name in module.__all__)]
