"""Guided tours of the paper's figures, as data (``tours.toml``), with claims rpam checks.

A tour belongs to one preset of :data:`rpam.PRESETS` (Fig 1 ... Fig 6) and has a few
steps. Each step sets explorer parameters (from a preset, from the previous step, plus
overrides), tells the student what to look at, and makes one *claim*. A claim is a kind
(``classify``, ``where``, ``mean_i`` ...) with its arguments and a text template: every
number the text states is filled in from what rpam computes (:func:`evaluate`), never
typed into the template. The loader refuses a template with a typed digit (figure names
such as "Fig 2b", equation numbers such as "(28)" and section numbers such as "§4.4" are
the only exceptions, :data:`ALLOWED_DIGITS`).

Angles are degrees at this boundary, A in 1/s, omega in rad/s, times in s.
"""

from __future__ import annotations

import ast
import functools
import math
import re
import string
import tomllib
from dataclasses import dataclass
from importlib import resources
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from .._solving import validate as V
from .explore import FAMILY_PARAMETERS, MAX_FAMILY
from .._solving.models import MODELS
from .._solving.presets import PRESETS
from .._solving.solve import DEFAULTS
from .._solving.validate import ParameterError

__all__ = ["TOURS", "Tour", "TourStep", "ClaimSpec", "Claim", "TourError", "get_tour", "load_tours",
           "evaluate", "evaluate_tour", "step_parameters", "step_explore_kwargs", "explore_step"]

#: Digits a template may contain outside its placeholders: figure names ("Fig 2b"),
#: equation numbers ("(28)", "(34b)") and section numbers ("§4.4"). Every other number
#: of a text is a placeholder filled by rpam.
ALLOWED_DIGITS = re.compile(r"Fig\.? ?[0-9]+[a-z]?|\([0-9]{1,2}[a-z]?\)|§[0-9]+(?:\.[0-9]+)*")

#: Parameters a step may set (the names of rpam/presets.toml: A and omega as multiples of
#: pi, ``values`` for the family's values), and their meaning in the explorer.
STEP_KEYS = ("models", "phi", "h", "theta0", "A_pi", "omega_pi", "family", "values",
             "duration", "t_end", "rotation", "x_axis", "window")
#: The keys of a step table.
STEP_TABLE_KEYS = ("title", "look", "preset", "set", "claim")
#: The keys of a tour table.
TOUR_TABLE_KEYS = ("title", "intro", "steps")
#: Values of the explorer's "plot i against" switch.
X_AXES = ("t", "theta_D")
#: Ways of giving the duration (the explorer's switch).
DURATIONS = ("t_end", "rotation")
#: The explorer's window of the averaged-i readout when a preset names none [deg].
DEFAULT_WINDOW = (120.0, 360.0)
#: The duration given as a rotation when a step switches to it without a value [deg].
DEFAULT_ROTATION = 360.0
#: Response names of :func:`rpam.classify` and :func:`rpam.where`.
STATES = ("locked", "slipping")
#: Names a bound expression of a ``mean_i`` claim may use (the curve's parameters).
BOUND_NAMES = ("phi", "h", "theta0")
#: Period of the axes [deg]: theta and theta + 180 deg are the same axis.
AXIS_PERIOD_DEG = 180.0

_PARAM_VALUE_NAMES = ("phi", "h", "theta0", "A", "omega", "t_end", "rotation", "values",
                      "window", "family", "b")


class TourError(ValueError):
    """A tour of ``tours.toml`` that cannot be used: the message names the tour, the step
    (1-based, with its title) and the key.

    Attributes
    ----------
    tour : str or None
    step : int or None
        1-based step number.
    key : str or None
        The key at fault, dotted (``set.phi``, ``claim.text``).
    """

    def __init__(self, message, *, tour=None, step=None, key=None, title=None):
        self.tour, self.step, self.key = tour, step, key
        where = []
        if tour is not None:
            where.append(f"tour {tour!r}")
        if step is not None:
            where.append(f"step {step}" + (f" ({title!r})" if title else ""))
        if key is not None:
            where.append(f"key {key!r}")
        super().__init__("tours.toml: " + (", ".join(where) + ": " if where else "") + message)


@dataclass(frozen=True, eq=False)
class ClaimSpec:
    """What a step claims: a kind, its arguments and the text template.

    Attributes
    ----------
    kind : str
        One of :data:`CLAIM_KINDS`.
    args : Mapping
        The kind's arguments as written (``model``, ``at``, ``expect`` ...).
    text : str
        Template with ``str.format`` placeholders, filled from the evaluated values.
    """

    kind: str
    args: Mapping[str, Any]
    text: str


@dataclass(frozen=True, eq=False)
class TourStep:
    """One step of a tour.

    Attributes
    ----------
    tour : str
        The tour's name (a preset name).
    index : int
        1-based position in the tour.
    title : str
    look : str
        What to look at, with the step's parameters filled in.
    preset : str or None
        The preset the step starts from (None: from the previous step).
    sets : Mapping
        The parameters the step sets, as written in tours.toml.
    parameters : Mapping
        Every explorer setting of the step, resolved (:func:`step_parameters`).
    claim : ClaimSpec
    """

    tour: str
    index: int
    title: str
    look: str
    preset: str | None
    sets: Mapping[str, Any]
    parameters: Mapping[str, Any]
    claim: ClaimSpec

    def __repr__(self):
        return f"TourStep({self.tour!r}, {self.index}, {self.title!r})"


@dataclass(frozen=True, eq=False)
class Tour:
    """A guided tour of one of the paper's figures.

    Attributes
    ----------
    name : str
        The preset it belongs to (``fig2b`` ...).
    figure : str
        The preset's title (``Fig 2b``).
    title : str
    intro : str
    steps : tuple of TourStep
    """

    name: str
    figure: str
    title: str
    intro: str
    steps: tuple

    def __len__(self):
        return len(self.steps)

    def __iter__(self):
        return iter(self.steps)

    def __getitem__(self, k):
        return self.steps[k]


@dataclass(frozen=True)
class Claim:
    """An evaluated claim.

    Attributes
    ----------
    holds : bool
        Whether rpam's computed values meet the claim's expectation.
    text : str
        The claim with every number filled in from ``values``.
    values : Mapping
        What rpam computed (and the parameters the text may name).
    kind : str
    expected : object
        The expectation as written (a response name, bounds, ...).
    """

    holds: bool
    text: str
    values: Mapping[str, Any]
    kind: str
    expected: Any = None


# --- template checks -------------------------------------------------------------------------
_FMT = string.Formatter()


def template_digits(text):
    """The digits of a template outside its placeholders that :data:`ALLOWED_DIGITS` does not
    excuse (a list of the offending snippets; empty when the template is clean)."""
    bad = []
    for literal, _field, _spec, _conv in _FMT.parse(text):
        rest = ALLOWED_DIGITS.sub("", literal)
        for m in re.finditer(r"[0-9]", rest):
            bad.append(rest[max(0, m.start() - 12): m.end() + 12])
    return bad


def _fields(text):
    out = []
    for _lit, field, spec, _conv in _FMT.parse(text):
        if field is None:
            continue
        root = re.split(r"[.\[]", field, maxsplit=1)[0]
        out.append((field, root, spec or ""))
    return out


def _check_template(text, names, err, key):
    if not isinstance(text, str) or not text.strip():
        raise err("a non-empty string", key)
    try:
        fields = _fields(text)
    except ValueError as exc:
        raise err(f"a valid template ({exc})", key) from None
    for field, root, spec in fields:
        if root == "" or root.isdigit():
            raise err(f"named placeholders only, not {{{field}}}", key)
        ok = root in names or (root.endswith(("_min", "_max")) and root[:-4] in names)
        if not ok:
            raise err(f"placeholder {{{field}}} names no value; known: {', '.join(sorted(names))}",
                      key)
        if "{" in spec:
            raise err(f"no nested placeholder in the format spec of {{{field}}}", key)
    bad = template_digits(text)
    if bad:
        raise err("no typed number: fill it from a placeholder (found "
                  + "; ".join(repr(b) for b in bad) + ")", key)


# --- bound expressions -------------------------------------------------------------------------
_OPS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b,
        ast.Mult: lambda a, b: a * b, ast.Div: lambda a, b: a / b}


def _bound_ast(expr):
    if isinstance(expr, bool):
        raise ValueError("a number or an expression in " + ", ".join(BOUND_NAMES))
    if isinstance(expr, (int, float)):
        expr = repr(float(expr))
    if not isinstance(expr, str):
        raise ValueError("a number or an expression in " + ", ".join(BOUND_NAMES))
    tree = ast.parse(expr, mode="eval")
    for node in ast.walk(tree):
        if isinstance(node, (ast.Expression, ast.BinOp, ast.UnaryOp, ast.USub, ast.UAdd,
                             ast.Load, *_OPS)):
            continue
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not \
                isinstance(node.value, bool):
            continue
        if isinstance(node, ast.Name) and node.id in BOUND_NAMES:
            continue
        raise ValueError("+ - * / of numbers and " + ", ".join(BOUND_NAMES))
    return tree


def _bound_eval(tree, env):
    def ev(n):
        if isinstance(n, ast.Expression):
            return ev(n.body)
        if isinstance(n, ast.Constant):
            return float(n.value)
        if isinstance(n, ast.Name):
            return float(env[n.id])
        if isinstance(n, ast.UnaryOp):
            v = ev(n.operand)
            return -v if isinstance(n.op, ast.USub) else v
        return _OPS[type(n.op)](ev(n.left), ev(n.right))

    return ev(tree)


def _bound_text(expr):
    s = expr if isinstance(expr, str) else f"{float(expr):g}"
    s = s.replace(" ", "").replace("theta0", "θ_T⁰").replace("phi", "φ")
    return s.replace("-", "−")


# --- claim kinds ---------------------------------------------------------------------------------
#: Claim kinds: their arguments (required, optional) and the values a text may name.
CLAIM_KINDS = MappingProxyType({
    "classify": {
        "required": ("model", "expect"), "optional": ("at", "transient_deg"),
        "values": ("at", "n", "state", "mean_i", "spread_i", "slips", "max_period_change",
                   "last_period_change", "drift", "periods"),
        "doc": "rpam.classify of the step's curve(s) of ``model`` is ``expect`` (locked/slipping)",
    },
    "where": {
        "required": ("model", "expect"), "optional": ("at",),
        "values": ("at", "n", "state", "rho", "rho_err", "a", "b", "a_c", "mean_i", "follow",
                   "lock_window"),
        "doc": "rpam.where of the step's parameters is ``expect`` (locked/slipping)",
    },
    "drift": {
        "required": ("model",), "optional": ("at", "rtol"),
        "values": ("at", "n", "drift", "predicted", "rho", "slips", "rel_error", "rtol", "state"),
        "doc": "the slipping curve's drift of i per turn (rpam.classify) is -rho x one turn, "
               "rho from rpam.where, within ``rtol`` (default 0.05)",
    },
    "mean_i": {
        "required": ("model",), "optional": ("at", "between", "below", "above", "tol", "window",
                                             "order"),
        "values": ("at", "n", "mean_i", "lower", "upper", "lower_expr", "upper_expr", "tol",
                   "mean_window"),
        "doc": "rpam.window_mean_i of the curve(s) lies between two bounds (or below/above one), "
               "widened by ``tol`` [deg]; ``order`` = increasing/decreasing over ``at``",
    },
    "converge": {
        "required": ("model",), "optional": ("tol", "window", "mod"),
        "values": ("n", "mean_i", "spread", "mean", "tol", "mod", "mean_window"),
        "doc": "the mean i of every curve of ``model`` agree within ``tol`` [deg] (modulo ``mod``)",
    },
    "lock_threshold": {
        "required": ("model",), "optional": (),
        "values": ("threshold", "name", "a_c", "b", "below", "above", "state_below",
                   "state_above", "n", "n_agree"),
        "doc": "the phi (double-shearing) or h (revised) of rpam's lock boundary separates the "
               "step's locked from its slipping curves (rpam.classify of every curve)",
    },
    "band": {
        "required": (), "optional": ("at",),
        "values": ("at", "n", "width", "width_min", "width_max", "lower", "upper"),
        "doc": "the free-rotating band of i is phi wide at every sample (eq 23)",
    },
    "cosserat_real": {
        "required": (), "optional": ("at",),
        "values": ("at", "n", "phi_max", "real", "none_fraction", "n_real", "n_not_real"),
        "doc": "each Cosserat-type curve is real at every sample iff phi <= phi_max, the largest "
               "phi the field allows (eq 36)",
    },
    "calibrate_h": {
        "required": ("i_target",), "optional": ("phi", "tol", "expect"),
        "values": ("phi", "i_target", "tol", "h", "h_low", "h_high", "i_at_h", "i_check",
                   "h_per_sin", "h_lock", "i_lock", "reason", "n", "cal_window"),
        "doc": "rpam.calibrate_h finds the h of the target averaged i (``expect = 'found'``, "
               "checked by rpam.mean_deviation; h / sin phi equal for several phi) or no h "
               "(``expect = 'none'``)",
    },
    "strain_path": {
        "required": (), "optional": ("expect",),
        "values": ("radius", "centre", "centre_beta", "error", "D_radius", "D_error",
                   "direction", "rotation_D", "rotation_E", "circuits", "per_circuit",
                   "t_end_run"),
        "doc": "the strain path is the circle (13) of radius A/omega, the rates the circle of "
               "radius 2A, and theta_D turns ``expect`` (clockwise)",
    },
})

#: Kinds whose ``at`` picks curves of the step's family (the others take it as parameter values).
_CURVE_KINDS = ("classify", "drift", "mean_i", "band", "cosserat_real")
_RATE_MODELS = ("double-shearing", "revised-double-shearing")


# --- loading -------------------------------------------------------------------------------------
def _number(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _preset_settings(name):
    """The explorer settings of a preset (defaults filled in); ``phi`` None where the preset
    gives a range of phi (Fig 6) that a step must replace."""
    p = PRESETS[name]
    out = {
        "models": tuple(p.get("models", ())),
        "phi": DEFAULTS["phi"], "h": DEFAULTS["h"], "theta0": DEFAULTS["theta0"],
        "A": DEFAULTS["A"], "omega": DEFAULTS["omega"],
        "duration": "t_end", "t_end": DEFAULTS["t_end"], "rotation": DEFAULT_ROTATION,
        "family": None, "values": (), "x_axis": "t",
        "window": tuple(float(w) for w in p.get("window_deg", DEFAULT_WINDOW)),
    }
    for key in ("h", "theta0", "A", "omega", "t_end"):
        if key in p:
            out[key] = float(p[key])
    if "phi" in p:
        out["phi"] = float(p["phi"]) if _number(p["phi"]) else None
    if "family" in p:
        out["family"] = p["family"]
        out["values"] = tuple(float(v) for v in p["values"])
    return out


def _resolve(base, sets, err):
    """Apply a step's ``set`` table to the settings ``base``."""
    s = dict(base)
    for key, v in sets.items():
        k = f"set.{key}"
        if key not in STEP_KEYS:
            hint = ""
            if key in ("A", "omega"):
                hint = f" (write {key}_pi = {key}/pi, as presets.toml does)"
            elif key == "family_values":
                hint = " (the family's values are 'values', as in presets.toml)"
            raise err(f"one of {', '.join(STEP_KEYS)}{hint}", k)
        try:
            if key == "models":
                if not isinstance(v, list) or not all(isinstance(m, str) for m in v):
                    raise err("a list of model names", k)
                for m in v:
                    if m not in MODELS:
                        raise err(f"model names of rpam.MODELS ({', '.join(MODELS)}), not {m!r}", k)
                if len(set(v)) != len(v):
                    raise err("each model once", k)
                s["models"] = tuple(v)
            elif key in ("phi", "theta0"):
                s[key] = V.in_range(key, v)
            elif key == "h":
                s["h"] = V.h_value(v)
            elif key in ("A_pi", "omega_pi"):
                if not _number(v):
                    raise err("a number (a multiple of pi)", k)
                s[key[:-3]] = V.in_range(key[:-3], float(v) * math.pi)
            elif key == "t_end":
                s["t_end"] = V.in_range("t_end", v)
                s["duration"] = "t_end"
            elif key == "rotation":
                r = V.real_scalar("rotation", v)
                if not r > 0:
                    raise err("a rotation of theta_D > 0 [deg]", k)
                s["rotation"] = r
                s["duration"] = "rotation"
            elif key == "duration":
                if v not in DURATIONS:
                    raise err(f"one of {', '.join(DURATIONS)}", k)
            elif key == "x_axis":
                if v not in X_AXES:
                    raise err(f"one of {', '.join(X_AXES)}", k)
                s["x_axis"] = v
            elif key == "family":
                if v != "none" and v not in FAMILY_PARAMETERS:
                    raise err(f"one of {', '.join(FAMILY_PARAMETERS)}, or 'none'", k)
                if v == "none":
                    s["family"], s["values"] = None, ()
                else:
                    if v != s["family"] and "values" not in sets:
                        raise err("the family's 'values' with it", k)
                    s["family"] = v
            elif key == "values":
                if not isinstance(v, list) or not 1 <= len(v) <= MAX_FAMILY or not all(
                        _number(x) for x in v):
                    raise err(f"a list of 1 to {MAX_FAMILY} numbers", k)
            elif key == "window":
                if not (isinstance(v, list) and len(v) == 2 and all(_number(x) for x in v)
                        and 0 <= v[0] < v[1]):
                    raise err("[low, high] rotation [deg], 0 <= low < high", k)
                s["window"] = (float(v[0]), float(v[1]))
        except ParameterError as exc:
            raise err(str(exc), k) from None
    if "t_end" in sets and "rotation" in sets and "duration" not in sets:
        raise err("t_end or rotation, not both (or say which with duration)", "set.rotation")
    if "duration" in sets:
        s["duration"] = sets["duration"]
    if "values" in sets:
        fam = s["family"]
        if fam is None:
            raise err("a family to vary (set family too)", "set.values")
        try:
            if fam == "h":
                s["values"] = tuple(V.h_value(x) for x in sets["values"])
            else:
                s["values"] = tuple(V.in_range(fam, x) for x in sets["values"])
        except ParameterError as exc:
            raise err(str(exc), "set.values") from None
    return s


def _check_claim(raw, params, err):
    if not isinstance(raw, dict):
        raise err("a table with kind, text and the kind's arguments", "claim")
    kind = raw.get("kind")
    if kind not in CLAIM_KINDS:
        raise err(f"one of {', '.join(CLAIM_KINDS)}, not {kind!r}", "claim.kind")
    spec = CLAIM_KINDS[kind]
    args = {k: v for k, v in raw.items() if k not in ("kind", "text")}
    for k in args:
        if k not in spec["required"] + spec["optional"]:
            raise err(f"an argument of kind {kind!r}: "
                      f"{', '.join(spec['required'] + spec['optional'])}", f"claim.{k}")
    for k in spec["required"]:
        if k not in args:
            raise err(f"required by kind {kind!r}", f"claim.{k}")
    fam, vals = params["family"], params["values"]
    models = params["models"]

    def key(k):
        return f"claim.{k}"

    # the model
    model = args.get("model")
    if "model" in args:
        if model not in MODELS:
            raise err(f"a model of rpam.MODELS, not {model!r}", key("model"))
        if kind in ("where", "drift", "lock_threshold") and model not in _RATE_MODELS:
            raise err(f"a rate model ({', '.join(_RATE_MODELS)}) for kind {kind!r}", key("model"))
        if kind in _CURVE_KINDS + ("converge", "lock_threshold") and model not in models:
            raise err(f"a model the step draws ({', '.join(models) or 'none'})", key("model"))
        if kind in ("classify", "drift", "mean_i", "converge") and MODELS[model].kind == "band":
            raise err("a model with one curve (not the free-rotating band)", key("model"))
    if kind == "band" and "free-rotating" not in models:
        raise err("the step to draw the free-rotating model", "claim.kind")
    if kind == "cosserat_real":
        if "cosserat" not in models:
            raise err("the step to draw the cosserat model", "claim.kind")
        if fam not in (None, "phi"):
            raise err("a step whose family, if any, is phi", "claim.kind")

    # at: family values
    if "at" in args:
        at = args["at"]
        if fam is None:
            raise err("a step with a family (at picks its curves)", key("at"))
        if at == "all":
            pass
        elif _number(at) or (isinstance(at, list) and at and all(_number(x) for x in at)):
            for x in (at if isinstance(at, list) else [at]):
                if not any(abs(float(x) - v) <= 1e-9 * max(1.0, abs(v)) for v in vals):
                    listed = ", ".join(f"{v:g}" for v in vals)
                    raise err(f"values of the step's family {fam} ({listed}), not {x!r}",
                              key("at"))
        else:
            raise err("a family value, a list of them, or 'all'", key("at"))

    # expectations
    n_cases = _n_cases(args.get("at"), vals)
    if kind in ("classify", "where"):
        ex = args["expect"]
        exs = ex if isinstance(ex, list) else [ex]
        if not exs or any(e not in STATES for e in exs):
            raise err(f"{' or '.join(STATES)}, or a list of them", key("expect"))
        if isinstance(ex, list) and len(ex) != n_cases:
            raise err(f"one expectation per case of 'at' ({n_cases})", key("expect"))
    turns = ("clockwise", "counterclockwise")
    if kind == "strain_path" and args.get("expect", "clockwise") not in turns:
        raise err("clockwise or counterclockwise", key("expect"))
    if kind == "calibrate_h":
        if args.get("expect", "found") not in ("found", "none"):
            raise err("found or none", key("expect"))
        ph = args.get("phi", params["phi"])
        phs = ph if isinstance(ph, list) else [ph]
        try:
            for p in phs:
                V.in_range("phi", p)
        except ParameterError as exc:
            raise err(str(exc), key("phi")) from None
        if not _number(args["i_target"]):
            raise err("a number [deg]", key("i_target"))
    for k in ("tol", "rtol", "transient_deg", "mod"):
        if k in args and not (_number(args[k]) and args[k] >= 0):
            raise err("a number >= 0", key(k))
    if "window" in args:
        w = args["window"]
        if not (isinstance(w, list) and len(w) == 2 and all(_number(x) for x in w)
                and 0 <= w[0] < w[1]):
            raise err("[low, high] rotation [deg], 0 <= low < high", key("window"))
    if kind == "mean_i":
        given = [k for k in ("between", "below", "above") if k in args]
        if len(given) != 1:
            raise err("exactly one of between, below, above", "claim.between")
        g = given[0]
        exprs = args[g] if g == "between" else [args[g]]
        if g == "between" and not (isinstance(exprs, list) and len(exprs) == 2):
            raise err("[lower, upper]: two numbers or expressions", key(g))
        for e in exprs:
            try:
                _bound_ast(e)
            except (ValueError, SyntaxError) as exc:
                raise err(f"a number or an expression ({exc})", key(g)) from None
        if "order" in args and args["order"] not in ("increasing", "decreasing"):
            raise err("increasing or decreasing", key("order"))
    if kind == "lock_threshold":
        need = "phi" if model == "double-shearing" else "h"
        if fam != need:
            raise err(f"a step whose family is {need} (the threshold lies between its curves)",
                      "claim.kind")
    if kind == "converge" and (fam is None or len(vals) < 2):
        raise err("a step with a family of at least two curves", "claim.kind")

    text = raw.get("text")
    names = set(spec["values"]) | set(_PARAM_VALUE_NAMES)
    _check_template(text, names, err, "claim.text")
    return ClaimSpec(kind=kind, args=MappingProxyType({k: _freeze(v) for k, v in args.items()}),
                     text=text)


def _freeze(v):
    return tuple(_freeze(x) for x in v) if isinstance(v, list) else v


def _n_cases(at, vals):
    if at is None:
        return 1
    if at == "all":
        return len(vals)
    return len(at) if isinstance(at, list) else 1


def _param_values(p):
    return {
        "phi": p["phi"], "h": p["h"], "theta0": p["theta0"], "A": p["A"], "omega": p["omega"],
        "t_end": p["t_end"], "rotation": p["rotation"], "values": p["values"],
        "window": p["window"], "family": p["family"] or "none", "b": p["A"] / p["omega"],
    }


def load_tours(text=None):
    """Read and check the tours (the package's ``tours.toml`` when ``text`` is None).

    Parameters
    ----------
    text : str, optional
        TOML text of tours; default the package data file.

    Returns
    -------
    Mapping of str -> Tour
        Read-only, in the file's order.

    Raises
    ------
    TourError
        For the first fault, naming the tour, the step and the key.
    """
    if text is None:
        text = resources.files(__package__).joinpath("tours.toml").read_text("utf-8")
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise TourError(f"not valid TOML ({exc})") from None
    tours = {}
    for name, t in raw.items():
        def terr(msg, key=None, _n=name):
            return TourError(msg, tour=_n, key=key)

        if name not in PRESETS:
            raise terr(f"a preset name of rpam.PRESETS ({', '.join(PRESETS)})")
        if not isinstance(t, dict):
            raise terr("a table with title, intro and steps")
        for k in t:
            if k not in TOUR_TABLE_KEYS:
                raise terr(f"one of {', '.join(TOUR_TABLE_KEYS)}", k)
        for k in ("title", "intro"):
            if not isinstance(t.get(k), str) or not t[k].strip():
                raise terr("a non-empty string", k)
            _check_template(t[k], set(), terr, k)
        steps_raw = t.get("steps")
        if not isinstance(steps_raw, list) or not 3 <= len(steps_raw) <= 6:
            raise terr("3 to 6 [[steps]]", "steps")
        steps = []
        prev = None
        for j, st in enumerate(steps_raw, start=1):
            title = st.get("title") if isinstance(st, dict) else None

            def err(msg, key=None, _n=name, _j=j, _t=title):
                return TourError(msg, tour=_n, step=_j, key=key, title=_t)

            if not isinstance(st, dict):
                raise err("a table")
            for k in st:
                if k not in STEP_TABLE_KEYS:
                    raise err(f"one of {', '.join(STEP_TABLE_KEYS)}", k)
            for k in ("title", "look", "claim"):
                if k not in st:
                    raise err("required", k)
            _check_template(title, set(), err, "title")
            preset = st.get("preset")
            if preset is not None and preset not in PRESETS:
                raise err(f"a preset name of rpam.PRESETS ({', '.join(PRESETS)})", "preset")
            if preset is None and prev is None:
                preset = name
            base = _preset_settings(preset) if preset is not None else prev
            sets = st.get("set", {})
            if not isinstance(sets, dict):
                raise err("a table of parameters", "set")
            params = _resolve(base, sets, err)
            if params["phi"] is None:
                raise err(f"phi: preset {preset!r} gives a range of phi; set one phi", "set.phi")
            pv = _param_values(params)
            _check_template(st["look"], set(pv), err, "look")
            try:
                look = st["look"].format(**pv)
            except (KeyError, IndexError, ValueError, TypeError) as exc:
                raise err(f"a template the step's parameters fill ({exc!r})", "look") from None
            claim = _check_claim(st["claim"], params, err)
            steps.append(TourStep(
                tour=name, index=j, title=title, look=look,
                preset=st.get("preset"),
                sets=MappingProxyType({k: _freeze(v) for k, v in sets.items()}),
                parameters=MappingProxyType(params), claim=claim,
            ))
            prev = params
        tours[name] = Tour(name=name, figure=PRESETS[name]["title"], title=t["title"],
                           intro=t["intro"], steps=tuple(steps))
    return MappingProxyType(tours)


# --- parameters -------------------------------------------------------------------------------
def step_parameters(step):
    """Every explorer setting of a step, resolved: degrees, A [1/s], omega [rad/s], s.

    Parameters
    ----------
    step : TourStep

    Returns
    -------
    Mapping
        ``models`` (tuple), ``phi``, ``h``, ``theta0`` [deg / -], ``A``, ``omega``,
        ``duration`` ("t_end" or "rotation"), ``t_end`` [s], ``rotation`` [deg],
        ``family`` (None or theta0/phi/h), ``values`` (tuple), ``x_axis`` ("t" or "theta_D"),
        ``window`` ((low, high) [deg] of the averaged-i readout). The names of the presets
        (:data:`rpam.PRESETS`); the explorer's "family_values" is ``values``.
    """
    return step.parameters


def step_explore_kwargs(step):
    """The arguments of :func:`rpam.explore` for a step: ``rpam.explore(**kw)``."""
    p = step.parameters
    return dict(
        models=tuple(p["models"]), phi=p["phi"], h=p["h"], theta0=p["theta0"], A=p["A"],
        omega=p["omega"], t_end=p["t_end"],
        rotation=p["rotation"] if p["duration"] == "rotation" else None,
        method="adaptive", family=p["family"], values=tuple(p["values"]),
        window=tuple(p["window"]),
    )


@functools.lru_cache(maxsize=64)
def _explore_cached(key):
    from .explore import explore

    return explore(**dict(key))


def explore_step(step):
    """The :class:`rpam.Exploration` of a step (cached within the process)."""
    return _explore_cached(tuple(sorted(step_explore_kwargs(step).items())))


# --- evaluation ---------------------------------------------------------------------------------
def _cases(step, at):
    """The family values a claim addresses: (list mode, values)."""
    vals = step.parameters["values"]
    if at is None:
        return False, [None]
    if at == "all":
        return True, list(vals)
    if isinstance(at, (list, tuple)):
        return True, [float(x) for x in at]
    return False, [float(at)]


def _curve(view, model, value):
    batch = view.curves[model]
    fam = view.family
    if value is None or len(batch) == 1:
        return batch[0]
    for r in batch:
        if abs(r.params[fam] - value) <= 1e-9 * max(1.0, abs(value)):
            return r
    raise KeyError(value)  # pragma: no cover - checked at load


def _case_params(step, value):
    p = dict(step.parameters)
    if value is not None:
        p[p["family"]] = value
    return p


def _collect(rows, listed):
    """Per-case dicts -> one dict: lists in list mode (with _min/_max of numbers)."""
    out = {}
    for k in rows[0]:
        col = [r[k] for r in rows]
        if not listed:
            out[k] = col[0]
            continue
        out[k] = col
        nums = [c for c in col if _number(c) or isinstance(c, np.floating)]
        if len(nums) == len(col):
            out[k + "_min"] = min(col)
            out[k + "_max"] = max(col)
    return out


def _expects(ex, n):
    return list(ex) if isinstance(ex, (list, tuple)) else [ex] * n


def _eval_classify(step, a):
    from .._analysis.measures import classify

    listed, cases = _cases(step, a.get("at"))
    view = explore_step(step)
    rows = []
    for v in cases:
        kw = {} if "transient_deg" not in a else {"transient_deg": a["transient_deg"]}
        c = classify(_curve(view, a["model"], v), **kw)
        rows.append({"at": v, "state": c.state, "mean_i": c.mean_i, "spread_i": c.spread_i,
                     "slips": c.slips, "max_period_change": c.max_period_change,
                     "last_period_change": c.last_period_change,
                     "drift": c.drift_deg_per_turn, "periods": c.periods})
    ex = _expects(a["expect"], len(rows))
    holds = all(r["state"] == e for r, e in zip(rows, ex))
    return holds, _collect(rows, listed) | {"n": len(rows)}, a["expect"]


def _where(model, p):
    from .._analysis.lockmap import where

    return where(model, phi=p["phi"], h=p["h"] if model == "revised-double-shearing" else None,
                 A=p["A"], omega=p["omega"], theta0=p["theta0"])


def _eval_where(step, a):
    listed, cases = _cases(step, a.get("at"))
    rows = []
    for v in cases:
        w = _where(a["model"], _case_params(step, v))
        rows.append({"at": v, "state": w.state, "rho": w.rho, "rho_err": w.rho_err, "a": w.a,
                     "b": w.b, "a_c": w.a_c, "mean_i": w.mean_i, "follow": 1.0 - w.rho,
                     "lock_window": w.window})
    ex = _expects(a["expect"], len(rows))
    holds = all(r["state"] == e for r, e in zip(rows, ex))
    return holds, _collect(rows, listed) | {"n": len(rows)}, a["expect"]


def _eval_drift(step, a):
    from .._analysis.measures import classify

    listed, cases = _cases(step, a.get("at"))
    view = explore_step(step)
    rtol = float(a.get("rtol", 0.05))
    rows = []
    for v in cases:
        c = classify(_curve(view, a["model"], v))
        w = _where(a["model"], _case_params(step, v))
        # i = pi/4 - u/2 drifts at -rho per unit of u/2 advance: -rho x (one turn) per turn
        turn = 2.0 * math.degrees(math.pi)
        pred = -w.rho * turn
        rel = abs(c.drift_deg_per_turn - pred) / abs(pred) if pred else math.inf
        rows.append({"at": v, "drift": c.drift_deg_per_turn, "predicted": pred, "rho": w.rho,
                     "slips": c.slips, "rel_error": rel, "state": c.state})
    holds = all(r["state"] == "slipping" and r["rel_error"] <= rtol for r in rows)
    return holds, _collect(rows, listed) | {"n": len(rows), "rtol": rtol}, f"rtol {rtol:g}"


def _window_of(step, a):
    w = a.get("window")
    return tuple(float(x) for x in w) if w is not None else tuple(step.parameters["window"])


def _eval_mean_i(step, a):
    from .._analysis.measures import window_mean_i

    listed, cases = _cases(step, a.get("at"))
    view = explore_step(step)
    window = _window_of(step, a)
    tol = float(a.get("tol", 0.0))
    if "between" in a:
        lo_e, hi_e = a["between"]
    elif "below" in a:
        lo_e, hi_e = None, a["below"]
    else:
        lo_e, hi_e = a["above"], None
    rows = []
    for v in cases:
        p = _case_params(step, v)
        env = {k: p[k] for k in BOUND_NAMES}
        lo = -math.inf if lo_e is None else _bound_eval(_bound_ast(lo_e), env)
        hi = math.inf if hi_e is None else _bound_eval(_bound_ast(hi_e), env)
        m = window_mean_i(_curve(view, a["model"], v), window)
        rows.append({"at": v, "mean_i": m, "lower": lo, "upper": hi,
                     "ok": lo - tol <= m <= hi + tol})
    holds = all(r.pop("ok") for r in rows)
    ms = [r["mean_i"] for r in rows]
    if a.get("order") == "increasing":
        holds = holds and all(x < y for x, y in zip(ms, ms[1:]))
    elif a.get("order") == "decreasing":
        holds = holds and all(x > y for x, y in zip(ms, ms[1:]))
    vals = _collect(rows, listed)
    for k in ("lower", "upper"):  # one number when the bound is the same for every case
        if listed and len(set(vals[k])) == 1:
            vals[k] = vals[k][0]
            vals.pop(k + "_min"), vals.pop(k + "_max")
    vals |= {
        "n": len(rows), "tol": tol, "mean_window": window,
        "lower_expr": "−∞" if lo_e is None else _bound_text(lo_e),
        "upper_expr": "∞" if hi_e is None else _bound_text(hi_e),
    }
    return holds, vals, {k: a[k] for k in ("between", "below", "above", "order") if k in a}


def _eval_converge(step, a):
    from .._analysis.measures import window_mean_i

    view = explore_step(step)
    window = _window_of(step, a)
    tol = float(a.get("tol", 1.0))
    mod = float(a.get("mod", 0.0))
    ms = [window_mean_i(r, window) for r in view.curves[a["model"]]]
    ref = ms[len(ms) // 2]
    red = [ref + ((m - ref + mod / 2) % mod - mod / 2) if mod else m for m in ms]
    spread = max(red) - min(red)
    vals = {"n": len(ms), "mean_i": ms, "mean_i_min": min(ms), "mean_i_max": max(ms),
            "spread": spread, "mean": float(np.mean(red)), "tol": tol, "mod": mod,
            "mean_window": window}
    return spread <= tol, vals, f"spread <= {tol:g}"


def _eval_lock_threshold(step, a):
    from .._analysis.measures import classify
    from .._analysis.lockmap import h_from_a, lock_boundary

    p = step.parameters
    model = a["model"]
    b = p["A"] / p["omega"]
    a_c = float(lock_boundary(b))
    if model == "double-shearing":
        # a = -b / sin(phi) locks for |a| >= a_c: sin(phi) <= b / a_c
        threshold = math.degrees(math.asin(min(1.0, b / a_c)))
        name, locked_below = "φ", True
    else:
        threshold = float(h_from_a(a_c, phi=p["phi"], b=b))
        name, locked_below = "h", False
    view = explore_step(step)
    states = {}
    for r in view.curves[model]:
        states[float(r.params[p["family"]])] = classify(r).state
    agree = sum((st == "locked") == ((v <= threshold) == locked_below) for v, st in states.items())
    below = [v for v in states if v < threshold]
    above = [v for v in states if v > threshold]
    vals = {"threshold": threshold, "name": name, "a_c": a_c, "b": b,
            "below": max(below) if below else math.nan, "above": min(above) if above else math.nan,
            "state_below": states[max(below)] if below else "none",
            "state_above": states[min(above)] if above else "none",
            "n": len(states), "n_agree": agree}
    holds = bool(below) and bool(above) and agree == len(states)
    return holds, vals, "locked " + ("below" if locked_below else "above")


def _eval_band(step, a):
    from .explore import band_deviation

    listed, cases = _cases(step, a.get("at"))
    view = explore_step(step)
    rows, holds = [], True
    for v in cases:
        r = _curve(view, "free-rotating", v)
        lo, hi = band_deviation(r)
        w = np.asarray(hi) - np.asarray(lo)
        phi = float(r.params["phi"])
        holds = holds and bool(np.all(np.abs(w - phi) <= 1e-9 * max(1.0, phi)))
        rows.append({"at": v, "width": float(np.mean(w)), "width_min": float(w.min()),
                     "width_max": float(w.max()), "lower": float(np.mean(lo)),
                     "upper": float(np.mean(hi))})
    return holds, _collect(rows, listed) | {"n": len(rows)}, "width = phi"


def _cosserat_phi_max(flow_result):
    """The largest phi [deg] at which the Cosserat-type model (34b) is real at every sample of
    the field: its realness test |4 W12 sin(phi) / 2|D|| <= 1 scales with sin(phi)."""
    from .._solving.models import _cosserat_deviation_rad
    from .._solving.flows import make_flow

    p = flow_result.params
    fl = make_flow("rpam", A=p["A"], omega=p["omega"])
    D11, D22, D12, W12 = fl.rates(np.asarray(flow_result.t))
    _, _, x = _cosserat_deviation_rad(np.asarray(D11), np.asarray(D22), np.asarray(D12),
                                      np.asarray(W12), math.pi / 2)
    k = float(np.max(np.abs(x)))  # max over the run of |x| at sin(phi) = 1
    return 90.0 if k <= 1.0 else math.degrees(math.asin(1.0 / k))


def _eval_cosserat_real(step, a):
    at = a.get("at", "all" if step.parameters["family"] == "phi" else None)
    listed, cases = _cases(step, at)
    view = explore_step(step)
    rows = []
    phi_max = None
    holds = True
    for v in cases:
        r = _curve(view, "cosserat", v)
        if phi_max is None:
            phi_max = _cosserat_phi_max(r)
        mask = np.ma.getmaskarray(r.i)
        real = not mask.any()
        phi = float(r.params["phi"])
        holds = holds and (real == (phi <= phi_max * (1 + 1e-12)))
        rows.append({"at": phi, "real": "real" if real else "not real",
                     "none_fraction": float(mask.mean())})
    vals = _collect(rows, listed) | {
        "n": len(rows), "phi_max": phi_max,
        "n_real": sum(r["real"] == "real" for r in rows),
        "n_not_real": sum(r["real"] != "real" for r in rows),
    }
    return holds, vals, "real iff phi <= phi_max"


def _eval_calibrate_h(step, a):
    from .._analysis.measures import mean_deviation
    from .._analysis.calibrate import calibrate_grid

    p = step.parameters
    ph = a.get("phi", p["phi"])
    listed = isinstance(ph, (list, tuple))
    phis = [float(x) for x in (ph if listed else [ph])]
    target = float(a["i_target"])
    tol = float(a.get("tol", 1.0))
    expect = a.get("expect", "found")
    window = tuple(p["window"])
    grid = calibrate_grid(phis, [target], tol, theta0=p["theta0"], A=p["A"], omega=p["omega"],
                          window=window)
    rows = []
    for k, phi in enumerate(phis):
        h = float(grid.h[k, 0])
        found = math.isfinite(h)
        i_check = (float(mean_deviation(phi=phi, h=h, theta0=p["theta0"], A=p["A"],
                                        omega=p["omega"], window=window))
                   if found else math.nan)
        rows.append({"phi": phi, "h": h, "h_low": float(grid.h_low[k, 0]),
                     "h_high": float(grid.h_high[k, 0]), "i_at_h": float(grid.i_at_h[k, 0]),
                     "i_check": i_check, "h_per_sin": h / math.sin(math.radians(phi)),
                     "h_lock": float(grid.h_lock[k]), "i_lock": float(grid.i_lock[k]),
                     "reason": str(grid.reason[k, 0]), "found": found})
    if expect == "found":
        holds = all(r["found"] and abs(r["i_check"] - target) <= tol
                    and r["h_low"] <= r["h"] <= r["h_high"] for r in rows)
        ratios = [r["h_per_sin"] for r in rows]
        if holds and len(ratios) > 1:
            holds = (max(ratios) - min(ratios)) <= 1e-4 * abs(ratios[0])
    else:
        holds = not any(r["found"] for r in rows)
    for r in rows:
        del r["found"]
    vals = _collect(rows, listed) | {"i_target": target, "tol": tol, "n": len(rows),
                                     "cal_window": window}
    return holds, vals, expect


def _eval_strain_path(step, a):
    from .explore import t_end_for_rotation

    p = step.parameters
    r = explore_step(step).flow
    Ea, Eb = np.asarray(r.E_alpha), np.asarray(r.E_beta)
    Da, Db = np.asarray(r.D_alpha), np.asarray(r.D_beta)
    centre = 0.5 * (Ea.max() + Ea.min())
    centre_beta = float(round(0.5 * (Eb.max() + Eb.min()), 12)) + 0.0
    radius = 0.5 * (Ea.max() - Ea.min())
    err = float(np.max(np.abs(np.hypot(Ea - centre, Eb) - radius)))
    D_radius = float(np.mean(np.hypot(Da, Db)))
    D_err = float(np.max(np.abs(np.hypot(Da, Db) - D_radius)))
    ang = np.unwrap(np.arctan2(Eb, Ea - centre))
    turned = float(ang[-1] - ang[0])
    direction = "clockwise" if turned < 0 else "counterclockwise"
    circuits = abs(turned) / (2 * math.pi)
    td, te = np.asarray(r.theta_D), np.asarray(r.theta_E)
    rotation_D = float(abs(td[-1] - td[0]))
    t_run = (float(r.t[-1]) if p["duration"] == "t_end"
             else t_end_for_rotation(p["rotation"], p["omega"]))
    vals = {"radius": float(radius), "centre": float(centre), "centre_beta": centre_beta,
            "error": err,
            "D_radius": D_radius, "D_error": D_err, "direction": direction,
            "rotation_D": rotation_D, "rotation_E": float(abs(te[-1] - te[0])),
            "circuits": circuits, "per_circuit": rotation_D / circuits if circuits else math.nan,
            "t_end_run": t_run}
    b, A = p["A"] / p["omega"], p["A"]
    # theta_D = pi/4 - omega t turns clockwise (decreasing) for omega > 0
    td_dir = "clockwise" if td[-1] < td[0] else "counterclockwise"
    expect = a.get("expect", "clockwise")
    holds = (abs(radius - b) <= 1e-9 * max(1.0, b) and abs(centre - b) <= 1e-9 * max(1.0, b)
             and abs(centre_beta) <= 1e-9 * max(1.0, b)
             and err <= 1e-9 * max(1.0, b) and abs(D_radius - 2 * A) <= 1e-9 * max(1.0, A)
             and D_err <= 1e-9 * max(1.0, A) and direction == expect and td_dir == expect)
    return holds, vals, expect


_EVALUATORS = {
    "classify": _eval_classify, "where": _eval_where, "drift": _eval_drift,
    "mean_i": _eval_mean_i, "converge": _eval_converge, "lock_threshold": _eval_lock_threshold,
    "band": _eval_band, "cosserat_real": _eval_cosserat_real, "calibrate_h": _eval_calibrate_h,
    "strain_path": _eval_strain_path,
}


@functools.lru_cache(maxsize=256)
def _evaluate_cached(step):
    c = step.claim
    try:
        holds, vals, expected = _EVALUATORS[c.kind](step, c.args)
    except ParameterError as exc:
        raise TourError(f"rpam could not evaluate the {c.kind} claim: {exc}",
                        tour=step.tour, step=step.index, key="claim", title=step.title) from exc
    values = _param_values(step.parameters)
    values.update(vals)
    try:
        text = c.text.format(**values)
    except (KeyError, IndexError, ValueError, TypeError) as exc:
        raise TourError(f"the claim's text does not format with its values ({exc!r})",
                        tour=step.tour, step=step.index, key="claim.text",
                        title=step.title) from None
    return Claim(holds=bool(holds), text=text, values=MappingProxyType(values), kind=c.kind,
                 expected=expected)


def evaluate(step):
    """Evaluate a step's claim through rpam.

    Parameters
    ----------
    step : TourStep

    Returns
    -------
    Claim
        ``holds``, the ``text`` with its numbers filled from what rpam computed, and the
        ``values``. Cached per step within the process.

    Raises
    ------
    TourError
        When rpam refuses the claim's computation (the message names the step).

    Examples
    --------
    >>> c = evaluate(TOURS["fig4b"][0])
    >>> c.holds, c.kind
    (True, 'classify')
    """
    return _evaluate_cached(step)


def evaluate_tour(tour):
    """Every claim of a tour (a :class:`Tour` or its name), in order."""
    if isinstance(tour, str):
        tour = get_tour(tour)
    return tuple(evaluate(s) for s in tour.steps)


#: Preset name -> Tour (read-only), from the package's tours.toml.
TOURS = load_tours()


def get_tour(name):
    """One tour by its preset name; the error lists the tours that exist."""
    try:
        return TOURS[name]
    except KeyError:
        raise ParameterError("tour", name, "one of " + ", ".join(TOURS)) from None
