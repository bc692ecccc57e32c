"""The state of one session: every setting the views read and write, as ``param``
parameters of one :class:`SessionState` (Panel's Viewer pattern: one state, many views).

Angles in degrees, A in 1/s, omega in rad/s, times in s, as at every public boundary of
rpam. Nothing here computes: :meth:`SessionState.explore_kwargs` only arranges the settings
into the arguments of :func:`rpam.explore`.
"""

from __future__ import annotations

import param

import rpam

from . import query
from .views.plots import MODEL_ORDER

#: Models shown when a session opens.
DEFAULT_MODELS = ["double-shearing", "revised-double-shearing", "cosserat", "coaxial", "free-rotating"]
#: Positions of the time cursor over [0, t_end].
CURSOR_STEPS = 200
#: The values offered when a parameter is first varied as a family.
DEFAULT_VALUES = {
    "theta0": "0, 22.5, 45, 67.5, 90",
    "phi": "10, 20, 30, 40",
    "h": "0.5, 1, 1.5, 2, 3, 5",
}
#: The settings that make a new solve (the others only move what is shown).
INPUTS = ("models", "phi", "h", "theta0", "chi", "flow", "A", "omega", "gamma_dot", "rate", "angle",
          "gamma_amplitude", "shape", "flow_file", "duration", "t_end", "rotation",
          "method", "dt", "family", "family_values", "window_lo", "window_hi")
#: The settings of each flow (rpam's FLOW_PARAMETERS, by the state's names).
FLOW_SETTINGS = {"rpam": ("A", "omega"), "simple-shear": ("gamma_dot",), "pure-shear": ("rate", "angle"),
                 "cyclic-simple-shear": ("gamma_amplitude", "gamma_dot", "shape"), "table": ("flow_file",)}
#: Settings of what is shown, not of the solve (in the link too).
VIEW_SETTINGS = ("x_axis", "cursor", "layout")
#: Controls whose messages are shown next to them.
CONTROLS = ("models", "phi", "h", "theta0", "chi", "flow", "A", "omega", "gamma_dot", "rate", "angle",
            "gamma_amplitude", "shape", "flow_file", "t_end", "rotation", "method", "dt",
            "family", "values", "window", "url", "other")
#: The flows offered, by label.
FLOW_LABELS = {"RPAM field (eq 8)": "rpam", "Simple shear": "simple-shear", "Pure shear": "pure-shear",
               "Cyclic simple shear": "cyclic-simple-shear", "Table of L(t) (a CSV file)": "table"}


class SessionState(param.Parameterized):
    """Every setting of one session (what its link holds)."""

    models = param.ListSelector(default=list(DEFAULT_MODELS),
                                objects={rpam.MODELS[m].title: m for m in MODEL_ORDER},
                                label="Models shown (each in its own colour)")
    phi = param.Number(rpam.DEFAULTS["phi"], softbounds=(0.5, 90.0), step=0.5,
                       label="φ, angle of internal friction [°]")
    h = param.Number(rpam.DEFAULTS["h"], softbounds=(0.0, 10.0), step=0.05,
                     label="h, revised double-shearing parameter [-]")
    theta0 = param.Number(rpam.DEFAULTS["theta0"], softbounds=(-90.0, 180.0), step=0.5,
                          label="θ_T⁰, initial stress axis [°]")
    chi = param.Number(0.0, step=0.5, label="χ, angle of dilatancy [°] (0: incompressible)")
    flow = param.Selector(default="rpam", objects=FLOW_LABELS, label="Flow (the loading path)")
    A = param.Number(rpam.DEFAULTS["A"], step=0.001, label="A, rate amplitude [1/s]")
    omega = param.Number(rpam.DEFAULTS["omega"], step=0.001, label="ω, rotation rate of the field [rad/s]")
    gamma_dot = param.Number(0.01, step=0.001, label="γ̇, shear rate [1/s] (cyclic: its magnitude)")
    rate = param.Number(0.01, step=0.001, label="D, principal stretching rate [1/s]")
    angle = param.Number(0.0, step=1.0, label="Angle of the stretching axis to X [°]")
    gamma_amplitude = param.Number(0.05, step=0.01, label="γ_a, shear strain amplitude [-]")
    shape = param.Selector(default="triangle", objects={"triangle (constant |γ̇|)": "triangle",
                                                        "sine": "sine"}, label="Wave form of γ(t)")
    #: the uploaded table: a file of this session's own (not in the link: a link cannot carry it)
    flow_file = param.String("", label="Table of L(t)")
    duration = param.Selector(default="t_end",
                              objects={"t_end [s]": "t_end", "rotation of θ_D [°]": "rotation"},
                              label="Duration given as")
    t_end = param.Number(rpam.DEFAULTS["t_end"], step=1.0, label="t_end, duration [s]")
    rotation = param.Number(360.0, step=10.0, label="Total rotation of θ_D [°]")
    method = param.Selector(default="adaptive", objects=["adaptive", "euler"],
                            label="Integration method (rate models)")
    dt = param.Number(rpam.DEFAULTS["dt"], step=1e-5, label="Δt, Euler step [s]")
    family = param.Selector(default="none",
                            objects={"none": "none", "θ_T⁰ [°]": "theta0", "φ [°]": "phi", "h [-]": "h"},
                            label="Curve family: vary")
    family_values = param.String(DEFAULT_VALUES["theta0"],
                                 label="Family values (comma-separated, unit of the varied parameter)")
    window_lo = param.Number(120.0, step=10.0, label="Average i from rotation [°]")
    window_hi = param.Number(360.0, step=10.0, label="to rotation [°]")
    x_axis = param.Selector(default="t", objects={"i against t [s]": "t", "i against θ_D [°]": "theta_D"},
                            label="Plot i against")
    cursor = param.Integer(0, bounds=(0, CURSOR_STEPS), label="Time cursor")
    layout = param.Selector(default="full",
                            objects={"Full": "full", "Projector": "presentation",
                                     "Phone": "phone", "Tablet": "tablet"},
                            label="Layout")
    csv_model = param.Selector(default="double-shearing",
                               objects={rpam.MODELS[m].title: m for m in MODEL_ORDER},
                               label="CSV of model")
    i_target = param.Number(-25.0, step=1.0, label="Target averaged i [°] (measured)")
    cal_tol = param.Number(1.0, step=0.1, label="Tolerance on the averaged i [°]")

    def current(self):
        """The solver inputs (:data:`INPUTS`) as a dict."""
        return {k: getattr(self, k) for k in INPUTS}

    def settings(self):
        """Every setting of the view (what the URL holds)."""
        out = self.current()
        out["values"] = out.pop("family_values")
        for key in VIEW_SETTINGS:
            out[key] = getattr(self, key)
        return out

    @classmethod
    def defaults(cls):
        """The default of every solver input."""
        return {k: cls.param[k].default for k in INPUTS}

    def query_objects(self):
        """The choices of the selectors a link may set (for :func:`query.read`)."""
        return {"models": list(MODEL_ORDER), "duration": list(self.param.duration.objects),
                "method": list(self.param.method.objects),
                "family": list(self.param.family.objects),
                "flow": list(self.param.flow.objects), "shape": list(self.param.shape.objects),
                "x_axis": list(self.param.x_axis.objects),
                "layout": list(self.param.layout.objects)}


def explore_kwargs(s):
    """The arguments of rpam.explore for the settings ``s`` (a dict of :data:`INPUTS`)."""
    fam = None if s["family"] == "none" else s["family"]
    vals = ()
    if fam:
        vals, err = query.parse_values(s["family_values"])
        if err:
            raise rpam.ParameterError("values", s["family_values"], err)
    flow = s["flow"]
    if flow == "table" and not s["flow_file"]:
        raise rpam.ParameterError("flow_file", None, "a table of L(t) uploaded under the flow (a CSV "
                                  "with the header t_s,L11_per_s,L12_per_s,L21_per_s,L22_per_s); "
                                  "a link cannot carry the file")
    # A and omega are always passed (explore uses them for the RPAM field only)
    flow_kw = {k: v for k, v in flow_settings(s).items() if k not in ("A", "omega")}
    return dict(
        phi=s["phi"], h=s["h"], theta0=s["theta0"], A=s["A"], omega=s["omega"], **flow_kw,
        t_end=s["t_end"], rotation=s["rotation"] if s["duration"] == "rotation" else None,
        method=s["method"], dt=s["dt"] if s["method"] == "euler" else None,
        family=fam, values=vals, window=(s["window_lo"], s["window_hi"]),
        chi=s["chi"] if s["chi"] else None,  # 0: the incompressible models, as before
    )


def flow_settings(s):
    """The flow of settings ``s`` and its own settings, as rpam's flow keywords
    (``{"flow": "pure-shear", "rate": ..., "angle": ...}``; an empty table name as None)."""
    flow = s["flow"]
    return {"flow": flow, **{k: (s[k] or None) if k == "flow_file" else s[k] for k in FLOW_SETTINGS.get(flow, ())}}


def models_of(s):
    """The models of settings ``s`` in drawing order."""
    return [m for m in MODEL_ORDER if m in s["models"]]


def control_of(err, kwargs, duration):
    """The control whose message shows the solver's ParameterError ``err``."""
    name = err.name
    if kwargs.get("family") and name == kwargs["family"]:
        return "values"
    if name == "t_end" and duration == "rotation":
        return "rotation"
    if name == "phi, h, theta0":
        return "values"
    return name if name in CONTROLS else "other"


#: Settings reset together when the solver blames a control (a link's values).
RESET = {"window": ("window_lo", "window_hi"), "rotation": ("rotation", "duration"),
         "dt": ("dt", "method"), "values": ("family_values", "family"), "flow_file": ("flow_file", "flow"),
         "other": ()}
