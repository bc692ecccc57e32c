"""rpam: the Rotation of Principal Axes Method of Jiang & Harris.

A designed planar isochoric flow turns the principal strain-rate axes at a steady
rate (theta_D = pi/4 - omega t); each double-shearing type model predicts how the
principal stress axes theta_T(t) follow, and i = theta_D - theta_T measures the
non-coaxiality. Angles are degrees at every public boundary, radians inside.

The whole public surface is listed in ``__all__``.
"""

__version__ = "0.1.0"

from ._plotting.animate import animate, render_frame
from ._analysis.measures import Response, classify, mean_deviation, rotation_of, window_mean_i
from ._analysis.calibrate import Calibration, CalibrationCurves, CalibrationGrid, calibrate_grid, calibrate_h, fig6_curves
from ._analysis.element import (
    SQUARE,
    axis_segments,
    DeformationGradient,
    ElementFrames,
    MohrCircle,
    StressState,
    characteristics,
    coulomb_points,
    deformation_gradient,
    element_frames,
    face_point,
    mohr_circle,
    stress_state,
)
from ._teaching.explore import Exploration, band_deviation, depends_on, explore, state_at, t_end_for_rotation
from ._fitting.fit import BASELINE as COMPARE_BASELINE
from ._fitting.fit import COMPARE_MODELS, Comparison, FitResult, Interval, compare, fit
from ._fitting.fit import DEFAULT_FREE as FIT_DEFAULT_FREE
from ._fitting.fit import MODEL_PARAMETERS as FIT_PARAMETERS
from ._solving.flows import FLOWS, CyclicSimpleShearFlow, Flow, PureShearFlow, RPAMFlow, SimpleShearFlow, TableFlow, read_table
from ._analysis.lockmap import (
    LOCK_WINDOW,
    LockMap,
    LockPoint,
    RotationNumber,
    a_for_mean_i,
    default_lock_map,
    h_for_mean_i,
    h_from_a,
    lock_boundary,
    lock_map,
    mean_i_ab,
    reduction,
    rotation_number,
    sin_phi_star,
    where,
)
from ._fitting.measured import Measured, read_measured
from ._solving.models import (
    MODELS,
    ModelSpec,
    coaxial,
    cosserat,
    double_shearing,
    free_rotating,
    get_model,
    revised_double_shearing,
    volumetric_rate,
)
from ._solving.presets import PRESETS, get_preset
from ._teaching.reproduce import reproduce
from ._solving.result import BatchResult, Result, read_csv
from ._solving.solve import DEFAULTS, solve, solve_batch
from ._teaching.tours import (
    TOURS,
    Claim,
    ClaimSpec,
    Tour,
    TourError,
    TourStep,
    evaluate,
    evaluate_tour,
    explore_step,
    get_tour,
    load_tours,
    step_explore_kwargs,
    step_parameters,
)
from ._solving.validate import EULER_STABILITY_LIMIT, LIMITS, PHI_MIN, ParameterError

__all__ = [
    "__version__",
    "solve",
    "solve_batch",
    "Result",
    "BatchResult",
    "read_csv",
    "ParameterError",
    "MODELS",
    "ModelSpec",
    "get_model",
    "FLOWS",
    "Flow",
    "RPAMFlow",
    "SimpleShearFlow",
    "PureShearFlow",
    "CyclicSimpleShearFlow",
    "TableFlow",
    "read_table",
    "DEFAULTS",
    "PRESETS",
    "get_preset",
    "LIMITS",
    "PHI_MIN",
    "EULER_STABILITY_LIMIT",
    "coaxial",
    "double_shearing",
    "revised_double_shearing",
    "free_rotating",
    "cosserat",
    "volumetric_rate",
    "window_mean_i",
    "rotation_of",
    "mean_deviation",
    "classify",
    "Response",
    "calibrate_h",
    "calibrate_grid",
    "Calibration",
    "CalibrationGrid",
    "fig6_curves",
    "CalibrationCurves",
    "read_measured",
    "Measured",
    "fit",
    "compare",
    "FIT_PARAMETERS",
    "FIT_DEFAULT_FREE",
    "COMPARE_MODELS",
    "COMPARE_BASELINE",
    "FitResult",
    "Comparison",
    "Interval",
    "reproduce",
    "reduction",
    "sin_phi_star",
    "h_from_a",
    "RotationNumber",
    "rotation_number",
    "lock_boundary",
    "mean_i_ab",
    "a_for_mean_i",
    "h_for_mean_i",
    "LOCK_WINDOW",
    "LockMap",
    "lock_map",
    "default_lock_map",
    "LockPoint",
    "where",
    "explore",
    "Exploration",
    "state_at",
    "t_end_for_rotation",
    "band_deviation",
    "depends_on",
    "deformation_gradient",
    "DeformationGradient",
    "stress_state",
    "StressState",
    "characteristics",
    "face_point",
    "mohr_circle",
    "MohrCircle",
    "coulomb_points",
    "axis_segments",
    "element_frames",
    "ElementFrames",
    "SQUARE",
    "TOURS",
    "Tour",
    "TourStep",
    "ClaimSpec",
    "Claim",
    "TourError",
    "get_tour",
    "load_tours",
    "evaluate",
    "evaluate_tour",
    "step_parameters",
    "step_explore_kwargs",
    "explore_step",
    "animate",
    "render_frame",
]
