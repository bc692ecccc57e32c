"""Exercises a teacher hands out and rpam checks, as data (``exercises.toml``).

Each exercise has a question template, the quantities that vary per student (ranges on a grid
of the precision the question shows them with), the quantities it fixes, the answer computed
by rpam (a named computation of :data:`COMPUTATIONS`, never typed in), its unit and absolute
tolerance, hints, and the explorer settings the question sets up (the explorer's link
parameters, :data:`LINK_KEYS`).

A student's variant is drawn from their id: every quantity is picked from its grid by
SHA-256 of the exercise's name, the student's id and the quantity's name (:func:`student_seed`),
so that the same student always gets the same variant, on every machine and every version of
numpy, and two students (almost always) different ones. The question shows each number as it
was drawn (the grid step is the precision shown; the loader refuses a format that would round
it) and the answer is computed from those same numbers.

Like the tours' claims, no number is typed into a template: the loader refuses a digit outside
the placeholders (:func:`rpam._teaching.tours.template_digits`).

Angles are degrees at this boundary, A in 1/s, omega in rad/s, times in s.
"""

from __future__ import annotations

import csv
import functools
import hashlib
import html
import io
import math
import os
import re
import string
import tomllib
from dataclasses import dataclass, field
from decimal import Decimal
from importlib import resources
from types import MappingProxyType
from typing import Any, Callable, Mapping
from urllib.parse import urlencode, urlsplit

import numpy as np

from .._solving.validate import ParameterError
from .tours import template_digits

__all__ = ["EXERCISES", "COMPUTATIONS", "LINK_KEYS", "STUDENT_ID_PATTERN", "Exercise", "Variant",
           "Feedback", "Computation", "ExerciseError", "get_exercise", "load_exercises",
           "student_seed", "check_student_id", "read_roster", "write_sheets", "exercise_link"]

#: The explorer's link parameters (app/rpam_explorer/query.py, KEYS) that an exercise may set.
LINK_KEYS = ("models", "phi", "h", "theta0", "chi", "A", "omega", "gamma_dot", "rate", "angle",
             "gamma_amplitude", "t_end", "rotation", "dt", "window_lo", "window_hi", "flow", "shape",
             "duration", "method", "family", "x_axis", "layout", "values", "cursor")
#: Link parameters holding words or lists (the others hold one number).
_TEXT_LINK_KEYS = ("models", "flow", "shape", "duration", "method", "family", "x_axis", "layout",
                   "values")

#: A student id (and an exercise name): ASCII letters and digits, then also ``.``, ``_`` and
#: ``-``, 1 to 64 characters. These are unreserved in a URL, so that a link carries an id as
#: it is, and safe as a file name.
STUDENT_ID_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")
#: The most rows and bytes a roster may have.
MAX_ROSTER_ROWS = 10_000
MAX_ROSTER_BYTES = 5_000_000
#: The longest answer text :meth:`Variant.check` reads.
MAX_ANSWER_CHARS = 100

#: The keys of an exercise's table.
EXERCISE_KEYS = ("title", "computation", "question", "unit", "tolerance", "hints", "vary", "given",
                 "settings")
#: Units an exercise may give its answer in ("-" : dimensionless; "" : a choice of names).
UNITS = {"deg": "°", "s": "s", "-": "", "1/s": "1/s", "": ""}


class ExerciseError(ValueError):
    """An exercise (of ``exercises.toml`` or a teacher's file) that cannot be used: the message
    names the file, the exercise and the key."""

    def __init__(self, message, *, exercise=None, key=None, source="exercises.toml"):
        self.exercise, self.key = exercise, key
        where = []
        if exercise is not None:
            where.append(f"exercise {exercise!r}")
        if key is not None:
            where.append(f"key {key!r}")
        super().__init__(f"{source}: " + (", ".join(where) + ": " if where else "") + message)


# --- the computations: every answer comes from rpam -----------------------------------------------
@dataclass(frozen=True)
class Computation:
    """A named computation of an exercise's answer from its quantities, through rpam.

    Attributes
    ----------
    name : str
    needs : tuple of str
        The quantities it needs (varied or given).
    defaults : Mapping
        Optional quantities and their values when the exercise gives none.
    answer : callable
        ``answer(q) -> float or str``: q holds the quantities and the derived field
        (``A`` [1/s], ``omega`` [rad/s], ``b``).
    kind : {"number", "choice"}
    choices : tuple of str
        The answers a ``choice`` accepts.
    secret : tuple of str
        Quantities a question or hint may not show (they give the answer away).
    record : callable or None
        ``record(q, uniform) -> CSV text``: the data the student works on (``uniform(n)``,
        n uniform deviates in [0, 1) from the variant's seed).
    derive : callable or None
        ``derive(q) -> dict``: further values the settings may name (``derived``).
    derived : tuple of str
        The names ``derive`` gives.
    doc : str
    """

    name: str
    needs: tuple
    answer: Callable
    doc: str
    defaults: Mapping = field(default_factory=dict)
    kind: str = "number"
    choices: tuple = ()
    secret: tuple = ()
    record: Callable | None = None
    derive: Callable | None = None
    derived: tuple = ()


def _field(q):
    """The designed field of the quantities: A [1/s] and omega [rad/s] from ``A_pi``/``b`` and
    ``omega_pi`` (multiples of pi), else rpam's defaults; b = A/omega."""
    from .._solving.solve import DEFAULTS

    omega = q["omega_pi"] * math.pi if "omega_pi" in q else DEFAULTS["omega"]
    if "b" in q:
        A = q["b"] * omega
    elif "A_pi" in q:
        A = q["A_pi"] * math.pi
    else:
        A = DEFAULTS["A"]
    return {"A": A, "omega": omega, "b": q["b"] if "b" in q else A / omega}


def _lock_phi(q):
    """Spencer's double-shearing model locks when |a| = b / sin(phi) >= a_c(b): below
    phi_c = asin(b / a_c(b)) (rpam.lock_boundary)."""
    from .._analysis.lockmap import lock_boundary

    b = q["b"]
    s = b / float(lock_boundary(b))
    if not s < 1.0:
        raise ExerciseError(f"b = {b:g}: the double-shearing model locks for every phi (b >= a_c(b))")
    return math.degrees(math.asin(s))


def _window(q):
    return (q["window_lo"], q["window_hi"])


def _revised_mean_i(q):
    """rpam.window_mean_i of the revised model over the window, run as the explorer runs it
    (the duration given as the window's upper rotation)."""
    from .._analysis.measures import window_mean_i
    from .._solving.solve import solve
    from .explore import t_end_for_rotation

    r = solve("revised-double-shearing", phi=q["phi"], h=q["h"], theta0=q["theta0"], A=q["A"],
              omega=q["omega"], t_end=t_end_for_rotation(q["window_hi"], q["omega"]))
    return float(window_mean_i(r, _window(q)))


def _calibrate_h(q):
    """rpam.calibrate_h: the h of the revised model whose mean i over the window is i_target."""
    from .._analysis.calibrate import calibrate_h

    c = calibrate_h(q["phi"], q["i_target"], theta0=q["theta0"], A=q["A"], omega=q["omega"],
                    window=_window(q))
    if not math.isfinite(c.h):
        raise ExerciseError(f"phi = {q['phi']:g}, i_target = {q['i_target']:g}: no h gives it")
    return float(c.h)


def _model_kwargs(q):
    kw = {"phi": q["phi"], "theta0": q["theta0"]}
    if q["model"] == "revised-double-shearing":
        kw["h"] = q["h"]
    return kw


def _exceed_time(q):
    """The first time [s] at which |i| exceeds ``angle``: bracketed on a dense run of rpam.solve,
    then found by Brent's method on rpam.solve's i at the end of runs of that length."""
    from scipy.optimize import brentq

    from .._solving.solve import solve

    kw = _model_kwargs(q) | {"A": q["A"], "omega": q["omega"]}
    r = solve(q["model"], t_end=q["t_end"], n_points=4001, **kw)
    excess = np.abs(np.ma.filled(np.ma.asarray(r.i, dtype=float), np.nan)) - q["angle"]
    over = np.flatnonzero(excess > 0)
    if over.size == 0 or over[0] == 0:
        raise ExerciseError(f"|i| does not cross {q['angle']:g} deg within t_end = {q['t_end']:g} s "
                            "from below")
    k = int(over[0])

    def g(t):
        return abs(float(solve(q["model"], t_end=t, n_points=2, **kw).i[-1])) - q["angle"]

    return float(brentq(g, float(r.t[k - 1]), float(r.t[k]), xtol=1e-12, rtol=1e-14))


def _simple_shear(q, t_end):
    from .._solving.solve import solve

    kw = _model_kwargs(q)
    if q.get("chi"):
        kw["chi"] = q["chi"]
    return solve(q["model"], flow="simple-shear", gamma_dot=q["gamma_dot"], t_end=t_end, **kw)


def _dilatant_eps_v(q):
    """eps_v (rpam.solve with chi > 0, extension positive) after a shear strain gamma of simple
    shear at gamma_dot: at t = gamma / gamma_dot."""
    r = _simple_shear(q, q["gamma"] / q["gamma_dot"])
    return float(r.eps_v[-1])


def _simple_shear_i(q):
    """The deviation i [deg] the model settles at under simple shear: rpam.solve's i at t_end."""
    return float(_simple_shear(q, q["t_end"]).i[-1])


def _which_model(q):
    """The record's generating model, by name."""
    return q["model"]


def _box_muller(u):
    u1, u2 = u[0::2], u[1::2]
    return np.sqrt(-2.0 * np.log1p(-u1)) * np.cos(2.0 * math.pi * u2)


def _record_theta_T(q, uniform):
    """A noisy theta_T record of the variant's model: rpam.solve at n_points samples over t_end,
    plus normal noise of standard deviation sigma (Box-Muller on the variant's deviates),
    rounded to ``decimals``; rpam's measured CSV (rpam.read_measured) with the loading and
    phi, theta0 in its metadata and no word of the model."""
    from .. import __version__
    from .._solving.solve import solve

    n = int(q["n_points"])
    r = solve(q["model"], A=q["A"], omega=q["omega"], t_end=q["t_end"], n_points=n, **_model_kwargs(q))
    noise = _box_muller(uniform(2 * n))[:n] * q["sigma"]
    theta = np.asarray(np.ma.filled(np.ma.asarray(r.theta_T, dtype=float), np.nan)) + noise
    if not np.all(np.isfinite(theta)):
        raise ExerciseError(f"the {q['model']} model is not real at phi = {q['phi']:g} deg")
    d = int(q["decimals"])
    meta = [("rpam", __version__), ("flow", "rpam"), ("A_per_s", repr(q["A"])),
            ("omega_rad_per_s", repr(q["omega"])), ("phi_deg", repr(q["phi"])),
            ("theta0_deg", repr(q["theta0"])), ("noise", f"normal, standard deviation {q['sigma']:g} deg")]
    buf = io.StringIO()
    for k, v in meta:
        buf.write(f"# {k}: {v}\n")
    buf.write("t_s,theta_T_deg,sigma_deg\n")
    for t, th in zip(np.asarray(r.t, dtype=float), theta):
        buf.write(f"{t:.{max(d, 3)}f},{th:.{d}f},{q['sigma']:g}\n")
    return buf.getvalue()


_FIELD_DEFAULTS = {"omega_pi": 0.1}
_WINDOW_DEFAULTS = {"window_lo": 120.0, "window_hi": 720.0}
_COMPARE_MODELS = ("coaxial", "double-shearing", "revised-double-shearing", "cosserat")

#: Name -> Computation: the answers an exercise may ask for (its ``computation`` key).
COMPUTATIONS = MappingProxyType({c.name: c for c in (
    Computation("lock_phi", ("b",), _lock_phi, defaults=_FIELD_DEFAULTS,
                doc="the phi [deg] below which Spencer's double-shearing model locks at b = A/omega "
                    "(rpam.lock_boundary; rpam.where agrees on either side)"),
    Computation("revised_mean_i", ("phi", "h"), _revised_mean_i,
                defaults={"theta0": 45.0, **_WINDOW_DEFAULTS, **_FIELD_DEFAULTS},
                doc="the mean deviation i [deg] of the revised model over a window of rotation "
                    "(rpam.window_mean_i)"),
    Computation("calibrate_h", ("phi", "i_target"), _calibrate_h,
                defaults={"theta0": 45.0, **_WINDOW_DEFAULTS, **_FIELD_DEFAULTS},
                doc="the h [-] of the revised model giving a target mean i (rpam.calibrate_h)"),
    Computation("exceed_time", ("phi", "angle"), _exceed_time,
                defaults={"model": "double-shearing", "h": 2.0, "theta0": 45.0, "t_end": 20.0,
                          **_FIELD_DEFAULTS},
                doc="the first time [s] at which |i| exceeds an angle (rpam.solve)"),
    Computation("dilatant_eps_v", ("phi", "chi", "gamma"), _dilatant_eps_v,
                defaults={"model": "revised-double-shearing", "h": 2.0, "theta0": 45.0,
                          "gamma_dot": 1.0},
                derive=lambda q: {"t_shear": q["gamma"] / q["gamma_dot"]}, derived=("t_shear",),
                doc="the volumetric strain eps_v [-] of a dilatant model after a shear strain "
                    "gamma of simple shear (rpam.solve with chi)"),
    Computation("simple_shear_i", ("phi",), _simple_shear_i,
                defaults={"model": "revised-double-shearing", "h": 2.0, "theta0": 45.0,
                          "gamma_dot": 1.0, "t_end": 40.0},
                doc="the deviation i [deg] a model settles at under simple shear (rpam.solve)"),
    Computation("which_model", ("model", "phi"), _which_model, kind="choice",
                choices=_COMPARE_MODELS, secret=("model",), record=_record_theta_T,
                defaults={"h": 2.0, "theta0": 45.0, "sigma": 1.5, "n_points": 41, "t_end": 20.0,
                          "decimals": 2, **_FIELD_DEFAULTS},
                doc="which model produced a noisy theta_T record (generated by rpam.solve; "
                    "rpam.compare ranks it first)"),
)})

#: Other spellings a ``choice`` answer may use (lower case, spaces as '-').
ALIASES = MappingProxyType({
    "spencer": "double-shearing", "ds": "double-shearing", "double-shear": "double-shearing",
    "spencer's": "double-shearing", "revised": "revised-double-shearing",
    "revised-double-shear": "revised-double-shearing", "cosserat-type": "cosserat",
    "coaxial-model": "coaxial",
})


# --- the seed -------------------------------------------------------------------------------------
def student_seed(exercise, student_id, tag=""):
    """The variant's seed: the first 8 bytes of SHA-256 of the exercise's name, the student's id
    and ``tag`` (a quantity's name, or ``record``), as an unsigned integer."""
    text = "\x00".join(("rpam-exercise", str(exercise), str(student_id), str(tag)))
    return int.from_bytes(hashlib.sha256(text.encode("utf-8")).digest()[:8], "big")


def _uniform(exercise, student_id, tag):
    """n uniform deviates in [0, 1) from SHAKE-256 of the exercise, the id and the tag (53 bits
    each): the same numbers on every machine."""
    key = "\x00".join(("rpam-exercise", str(exercise), str(student_id), str(tag))).encode("utf-8")

    def uniform(n):
        raw = np.frombuffer(hashlib.shake_256(key).digest(8 * n), dtype=">u8")
        return (raw >> np.uint64(11)).astype(float) / float(1 << 53)

    return uniform


def check_student_id(student_id, *, name="student_id"):
    """``student_id`` if it is a valid id (:data:`STUDENT_ID_PATTERN`), else a ParameterError."""
    if not isinstance(student_id, str) or not STUDENT_ID_PATTERN.fullmatch(student_id):
        shown = student_id if not isinstance(student_id, str) or len(student_id) <= 70 \
            else student_id[:70] + "…"
        raise ParameterError(name, shown, "1 to 64 characters: ASCII letters and digits, then "
                             "also '.', '_' and '-' (no space)")
    return student_id


# --- the data types ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Feedback:
    """What :meth:`Variant.check` says of an answer.

    Attributes
    ----------
    right : bool
    message : str
        One sentence for the student: right or not, and how far off with the unit (never rpam's
        value itself).
    answer : object
        The answer as given.
    value : float, str or None
        The answer as read (a number, or a choice's name); None when it could not be read.
    error : float or None
        value - expected, in the unit (numbers only).
    expected : float or str
        rpam's answer (for the teacher, or to show when the teacher's settings say so).
    unit : str
    hints : tuple of str
        The exercise's hints after a wrong answer, none after a right one.
    """

    right: bool
    message: str
    answer: Any
    value: Any
    error: float | None
    expected: Any
    unit: str
    hints: tuple = ()


@dataclass(frozen=True, eq=False)
class Variant:
    """One student's variant of an exercise.

    Attributes
    ----------
    exercise : str
        The exercise's name.
    student_id : str
    seed : int
        :func:`student_seed` of the exercise and the id.
    title, question : str
        The question with the student's numbers, as they are shown.
    values : Mapping
        The varied quantities drawn for this student (name -> number or name).
    given : Mapping
        The quantities the exercise fixes.
    answer : float or str
        rpam's answer, computed from ``values`` and ``given``.
    unit : str
        ``deg``, ``s``, ``-`` (dimensionless) ...; ``""`` for a choice.
    tolerance : float or None
        Absolute, in the unit (None for a choice).
    hints : tuple of str
    settings : Mapping
        The explorer's link parameters the question sets up (name -> text, as a link carries it:
        pass it to the explorer's link reader).
    kind : {"number", "choice"}
    choices : tuple of str
        The accepted answers of a choice.
    has_record : bool
        Whether :meth:`record_csv` gives the student's data.
    computation : str
        The name of its :data:`COMPUTATIONS` entry.
    """

    exercise: str
    student_id: str
    seed: int
    title: str
    question: str
    values: Mapping
    given: Mapping
    answer: Any
    unit: str
    tolerance: float | None
    hints: tuple
    settings: Mapping
    kind: str
    choices: tuple
    has_record: bool
    computation: str

    def __repr__(self):
        return f"Variant({self.exercise!r}, {self.student_id!r})"

    def quantities(self):
        """The values and the given quantities with the field they set (A, omega, b), as the
        computation receives them."""
        q = dict(self.given)
        q.update(self.values)
        q.update(_field(q))
        comp = COMPUTATIONS[self.computation]
        return q | (comp.derive(q) if comp.derive is not None else {})

    def record_csv(self):
        """The student's record (rpam's measured CSV text, read by rpam.read_measured)."""
        comp = COMPUTATIONS[self.computation]
        if comp.record is None:
            raise ParameterError("exercise", self.exercise, "an exercise with a record "
                                 "(computation which_model)")
        return comp.record(self.quantities(), _uniform(self.exercise, self.student_id, "record"))

    def check(self, answer, *, attempt=None):
        """Check a student's answer.

        Parameters
        ----------
        answer : str, int or float
            A number (text such as ``"22.5"``, ``"22,5"``, ``"22.5 deg"``, ``"−3"``) or, for a
            choice, a name (case and spaces do not matter).
        attempt : int, optional
            The attempt's number (1, 2 ...): a wrong answer is given that many hints. Default:
            all of them.

        Returns
        -------
        Feedback
            Never raises for any answer: an answer that is not a number (or not a choice) gives
            a Feedback saying so, naming the answer and the expected unit.
        """
        hints = self.hints if attempt is None else self.hints[:max(0, int(attempt))]
        if self.kind == "choice":
            return self._check_choice(answer, hints)
        value, why = _read_number(answer, self.unit)
        unit = _unit_text(self.unit)
        if value is None:
            return Feedback(False, f"{_show(answer)} is not {why}: give a number"
                            + (f" in {self.unit}" if self.unit not in ("-", "") else " without unit")
                            + ", such as 12.5", answer, None, None, self.answer,
                            self.unit, hints)
        err = value - float(self.answer)
        off = abs(err)
        if off <= self.tolerance * (1 + 1e-12):
            return Feedback(True, f"Right: within {_num(self.tolerance)}{unit} of rpam's value "
                            f"({_num(off)}{unit} off).", answer, value, err, self.answer, self.unit)
        side = "too high" if err > 0 else "too low"
        return Feedback(False, f"Not yet: {_num(off)}{unit} {side} (the tolerance is "
                        f"{_num(self.tolerance)}{unit}).", answer, value, err, self.answer,
                        self.unit, hints)

    def _check_choice(self, answer, hints):
        if not isinstance(answer, str) or len(answer) > MAX_ANSWER_CHARS:
            return Feedback(False, f"{_show(answer)} is not a name: give one of "
                            f"{', '.join(self.choices)}", answer, None, None, self.answer, "", hints)
        name = re.sub(r"[\s_]+", "-", answer.strip().lower())
        name = ALIASES.get(name, name)
        if name not in self.choices:
            return Feedback(False, f"{_show(answer)} is not one of {', '.join(self.choices)}",
                            answer, None, None, self.answer, "", hints)
        if name == self.answer:
            return Feedback(True, f"Right: the record is from the {name} model.", answer, name,
                            None, self.answer, "")
        return Feedback(False, f"Not yet: the record is not from the {name} model.", answer, name,
                        None, self.answer, "", hints)


@dataclass(frozen=True, eq=False)
class Exercise:
    """An exercise: its template, the quantities that vary and the computation of its answer.

    Attributes
    ----------
    name : str
        As in links (``?exercise=NAME``): :data:`STUDENT_ID_PATTERN`.
    title, question : str
        Templates (``str.format`` placeholders of the quantities).
    computation : str
        A name of :data:`COMPUTATIONS`.
    unit : str
    tolerance : float or None
    hints : tuple of str
        Templates.
    vary : Mapping
        Quantity -> ``{"min", "max", "step"}`` (a grid; the step is the precision shown) or
        ``{"choices": [...]}``.
    given : Mapping
        Quantity -> value fixed for every student (the computation's defaults filled in).
    settings : Mapping
        Link parameter -> value or ``"{quantity}"`` (a quantity, or A, omega, b of the field).
    kind : {"number", "choice"}
    """

    name: str
    title: str
    question: str
    computation: str
    unit: str
    tolerance: float | None
    hints: tuple
    vary: Mapping
    given: Mapping
    settings: Mapping
    kind: str

    def __repr__(self):
        return f"Exercise({self.name!r})"

    def draw(self, student_id):
        """The varied quantities of a student's variant (name -> value)."""
        out = {}
        for qname, spec in self.vary.items():
            u = float(_uniform(self.name, student_id, qname)(1)[0])
            if "choices" in spec:
                out[qname] = spec["choices"][min(int(u * len(spec["choices"])), len(spec["choices"]) - 1)]
            else:
                n = spec["n"]
                k = min(int(u * n), n - 1)
                out[qname] = round(spec["min"] + k * spec["step"], spec["decimals"]) + 0.0  # as _grid
        return out

    def variant(self, student_id):
        """The variant of one student (a :func:`check_student_id` id); the last few thousand are
        kept (a Variant is immutable), so that a page and its answers do not compute it again.

        Examples
        --------
        >>> v = get_exercise("lock-phi").variant("s01")
        >>> dict(v.values), v.unit, v.tolerance
        ({'b': 0.708}, 'deg', 0.1)
        """
        check_student_id(student_id)
        return _variant(self, student_id)

    def _make_variant(self, student_id):
        values = self.draw(student_id)
        comp = COMPUTATIONS[self.computation]
        q = dict(self.given)
        q.update(values)
        q.update(_field(q))
        if comp.derive is not None:
            q.update(comp.derive(q))
        fmt = {k: v for k, v in q.items() if k in values or k in self.given}
        question = self.question.format(**fmt)
        _check_shown(self.question, fmt, values, self.name)
        answer = comp.answer(q)
        settings = {}
        for key, v in self.settings.items():
            if isinstance(v, str) and _REF.fullmatch(v):
                v = q[_REF.fullmatch(v).group(1)]
            settings[key] = _link_text(key, v)
        v = Variant(
            exercise=self.name, student_id=student_id, seed=student_seed(self.name, student_id),
            title=self.title.format(**fmt), question=question,
            values=MappingProxyType(values), given=self.given, answer=answer, unit=self.unit,
            tolerance=self.tolerance, hints=tuple(h.format(**fmt) for h in self.hints),
            settings=MappingProxyType(settings), kind=comp.kind, choices=comp.choices,
            has_record=comp.record is not None, computation=self.computation)
        return v


@functools.lru_cache(maxsize=4096)
def _variant(exercise, student_id):
    return exercise._make_variant(student_id)


# --- reading answers ------------------------------------------------------------------------------
def _show(answer):
    text = answer if isinstance(answer, str) else repr(answer)
    return repr(text if len(text) <= 40 else text[:40] + "…")


def _num(x):
    return f"{x:.3g}" if abs(x) >= 1e-3 or x == 0 else f"{x:.2e}"


def _unit_text(unit):
    return "" if unit in ("-", "") else (" deg" if unit == "deg" else f" {unit}")


_UNIT_WORDS = {"deg": ("°", "deg", "degrees", "degree"), "s": ("s", "sec", "seconds", "second"),
               "1/s": ("1/s", "s⁻¹", "/s"), "-": ()}


def _read_number(answer, unit):
    """(float, None) or (None, what it is not)."""
    if isinstance(answer, bool):
        return None, "a number"
    if isinstance(answer, (int, float, np.integer, np.floating)):
        try:
            v = float(answer)
        except OverflowError:  # an int beyond the doubles
            return None, "a finite number"
        return (v, None) if math.isfinite(v) else (None, "a finite number")
    if not isinstance(answer, str):
        return None, "a number"
    if len(answer) > MAX_ANSWER_CHARS:
        return None, f"a number (at most {MAX_ANSWER_CHARS} characters)"
    s = answer.strip().replace("\u2212", "-").replace("\u2009", "").replace(" ", "")
    for word in sorted(_UNIT_WORDS.get(unit, ()), key=len, reverse=True):
        if s.lower().endswith(word) and len(s) > len(word):
            s = s[: -len(word)]
            break
    if s.count(",") == 1 and "." not in s:
        s = s.replace(",", ".")
    if not re.fullmatch(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?", s):
        return None, "a number"
    v = float(s)
    return (v, None) if math.isfinite(v) else (None, "a finite number")


# --- loading ---------------------------------------------------------------------------------------
_REF = re.compile(r"\{([A-Za-z_][A-Za-z0-9_]*)\}")
_FMT = string.Formatter()
_FIELD_NAMES = ("A", "omega", "b")
#: Quantities every computation takes: the field as b or A_pi, and omega_pi (:func:`_field`).
_FIELD_QUANTITIES = ("b", "A_pi", "omega_pi")


def _decimals(*xs):
    return max(max(0, -Decimal(repr(float(x))).normalize().as_tuple().exponent) for x in xs)


def _link_text(key, v):
    """A setting as a link carries it: numbers as the shortest text that reads back, lists of
    names comma-joined, words as they are."""
    if isinstance(v, (list, tuple)):
        return ",".join(str(x) for x in v)
    if isinstance(v, bool):
        raise TypeError(key)
    if isinstance(v, (int, float)) and key not in _TEXT_LINK_KEYS:
        return repr(float(v))
    return str(v)


def _grid(spec, most=2001):
    """The values a quantity is drawn from (at most ``most`` of them, evenly spread)."""
    if "choices" in spec:
        return list(spec["choices"])
    ks = np.unique(np.linspace(0, spec["n"] - 1, min(spec["n"], most)).round().astype(int))
    return [round(spec["min"] + int(k) * spec["step"], spec["decimals"]) + 0.0 for k in ks]


def _check_shown(template, fmt, values, name, key="question"):
    """Every varied number a template shows reads back as the number drawn."""
    for _lit, fld, spec, conv in _FMT.parse(template):
        if fld is None or fld not in values or isinstance(values[fld], str):
            continue
        shown = format(fmt[fld], spec or "")
        try:
            back = float(shown.replace("\u2212", "-"))
        except ValueError:
            raise ExerciseError(f"{{{fld}:{spec}}} shows {shown!r}, not a plain number", exercise=name,
                                key=key) from None
        if not math.isclose(back, values[fld], rel_tol=1e-12, abs_tol=1e-12):
            raise ExerciseError(f"{{{fld}:{spec}}} shows {values[fld]!r} as {shown!r}: show it with "
                                "the precision of its step", exercise=name, key=key)


def _check_template(text, names, secret, err, key):
    if not isinstance(text, str) or not text.strip():
        raise err("a non-empty string", key)
    try:
        parsed = list(_FMT.parse(text))
    except ValueError as exc:
        raise err(f"a valid template ({exc})", key) from None
    for _lit, fld, spec, conv in parsed:
        if fld is None:
            continue
        if fld not in names:
            raise err(f"placeholder {{{fld}}} names no quantity; known: {', '.join(sorted(names))}", key)
        if fld in secret:
            raise err(f"placeholder {{{fld}}} gives the answer away", key)
        if spec and "{" in spec:
            raise err(f"no nested placeholder in the format spec of {{{fld}}}", key)
    bad = template_digits(text)
    if bad:
        raise err("no typed number: fill it from a placeholder (found "
                  + "; ".join(repr(b) for b in bad) + ")", key)


def _number(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _load_vary(raw, err):
    out = {}
    if not isinstance(raw, dict) or not raw:
        raise err("a table of at least one quantity that varies", "vary")
    for qname, spec in raw.items():
        key = f"vary.{qname}"
        if not isinstance(spec, dict):
            raise err("a table {min, max, step} or {choices}", key)
        if "choices" in spec:
            ch = spec["choices"]
            if set(spec) != {"choices"} or not isinstance(ch, list) or not ch or \
                    not all(isinstance(c, str) and c for c in ch) or len(set(ch)) != len(ch):
                raise err("choices = a list of different names", key)
            out[qname] = MappingProxyType({"choices": tuple(ch)})
            continue
        if set(spec) != {"min", "max", "step"} or not all(_number(spec[k]) for k in spec):
            raise err("min, max and step, numbers", key)
        lo, hi, step = (float(spec[k]) for k in ("min", "max", "step"))
        if not (step > 0 and hi > lo):
            raise err("min < max and step > 0", key)
        n = (hi - lo) / step
        if abs(n - round(n)) > 1e-9 * max(1.0, n):
            raise err(f"a step that divides max - min ({hi:g} - {lo:g} by {step:g})", key)
        out[qname] = MappingProxyType({"min": lo, "max": hi, "step": step, "n": int(round(n)) + 1,
                                       "decimals": _decimals(lo, hi, step)})
    return MappingProxyType(out)


def _check_setting(key, v, names, err):
    from .._solving.flows import FLOWS
    from .._solving.models import MODELS

    k = f"settings.{key}"
    if key not in LINK_KEYS:
        raise err(f"one of the explorer's link parameters ({', '.join(LINK_KEYS)})", k)
    if isinstance(v, str) and _REF.fullmatch(v):
        if _REF.fullmatch(v).group(1) not in names:
            raise err(f"{v} names no quantity; known: {', '.join(sorted(names))}", k)
        return
    if key == "models":
        ms = v if isinstance(v, list) else (v.split(",") if isinstance(v, str) else None)
        if not ms or not all(isinstance(m, str) and m.strip() in MODELS for m in ms):
            raise err(f"model names of rpam.MODELS ({', '.join(MODELS)})", k)
    elif key == "flow":
        if v not in FLOWS:
            raise err(f"one of {', '.join(FLOWS)}", k)
    elif key in _TEXT_LINK_KEYS:
        if not isinstance(v, str):
            raise err("a word", k)
    elif not _number(v):
        raise err("a number or \"{quantity}\"", k)


def _parse_exercises(raw, source):
    exercises = {}
    for name, t in raw.items():
        def err(msg, key=None, _n=name):
            return ExerciseError(msg, exercise=_n, key=key, source=source)

        if not STUDENT_ID_PATTERN.fullmatch(name):
            raise err("a name of letters, digits, '.', '_' and '-' (it goes into links)")
        if not isinstance(t, dict):
            raise err("a table of " + ", ".join(EXERCISE_KEYS))
        for k in t:
            if k not in EXERCISE_KEYS:
                raise err(f"one of {', '.join(EXERCISE_KEYS)}", k)
        for k in ("title", "computation", "question"):
            if k not in t:
                raise err("required", k)
        comp = COMPUTATIONS.get(t["computation"])
        if comp is None:
            raise err(f"one of {', '.join(COMPUTATIONS)}", "computation")
        vary = _load_vary(t.get("vary"), err)
        given_raw = t.get("given", {})
        if not isinstance(given_raw, dict):
            raise err("a table of quantities", "given")
        for qname, v in given_raw.items():
            if qname in vary:
                raise err("a quantity is varied or given, not both", f"given.{qname}")
            if not (_number(v) or isinstance(v, str)):
                raise err("a number or a name", f"given.{qname}")
        given = dict(comp.defaults)
        given.update({k: (float(v) if _number(v) else v) for k, v in given_raw.items()})
        for qname in vary:
            given.pop(qname, None)
        known = set(comp.needs) | set(comp.defaults) | set(_FIELD_QUANTITIES)
        for qname in list(vary) + list(given_raw):
            if qname not in known:
                raise err(f"a quantity of the computation {comp.name} "
                          f"({', '.join(sorted(known))})", qname)
        missing = [n for n in comp.needs if n not in vary and n not in given]
        if missing:
            raise err(f"the computation {comp.name} needs {', '.join(missing)} (vary or given)",
                      "vary")
        names = set(vary) | set(given)
        shown_names = names
        _check_template(t["title"], shown_names, comp.secret, err, "title")
        _check_template(t["question"], shown_names, comp.secret, err, "question")
        hints = t.get("hints", [])
        if not isinstance(hints, list) or not hints:
            raise err("a list of at least one hint", "hints")
        for k, h in enumerate(hints):
            _check_template(h, shown_names, comp.secret, err, f"hints[{k}]")
        unit = t.get("unit", "" if comp.kind == "choice" else None)
        if comp.kind == "choice":
            if unit != "" or "tolerance" in t:
                raise err("no unit or tolerance: the answer is a name", "unit")
            tol = None
        else:
            if unit not in UNITS or unit == "":
                raise err(f"one of {', '.join(repr(u) for u in UNITS if u)}", "unit")
            tol = t.get("tolerance")
            if not _number(tol) or tol <= 0:
                raise err("a number > 0 (absolute, in the unit)", "tolerance")
            tol = float(tol)
        settings_raw = t.get("settings", {})
        if not isinstance(settings_raw, dict):
            raise err("a table of the explorer's link parameters", "settings")
        for key, v in settings_raw.items():
            _check_setting(key, v, names | set(_FIELD_NAMES) | set(comp.derived), err)
        ex = Exercise(name=name, title=t["title"], question=t["question"], computation=comp.name,
                      unit=unit, tolerance=tol, hints=tuple(hints), vary=vary,
                      given=MappingProxyType(given), settings=MappingProxyType(dict(settings_raw)),
                      kind=comp.kind)
        # every template formats, and shows every value of every grid as it is drawn
        texts = (("question", ex.question), ("title", ex.title),
                 *((f"hints[{k}]", h) for k, h in enumerate(ex.hints)))
        grids = {q: _grid(s) for q, s in vary.items()}
        for j in range(max(len(g) for g in grids.values())):
            vals = {q: g[j % len(g)] for q, g in grids.items()}
            fmt = {**given, **vals}
            for key, text in texts:
                try:
                    text.format(**fmt)
                except (KeyError, IndexError, ValueError, TypeError) as exc:
                    raise err(f"the template does not format with its quantities ({exc!r})", key) \
                        from None
                _check_shown(text, fmt, vals, name, key)
        exercises[name] = ex
    return exercises


def load_exercises(source=None, beside=None):
    """Read and check exercises: the package's ``exercises.toml`` (None), a TOML file (a path)
    or TOML text (a str holding a newline).

    ``beside``: exercises the file's are added to (a teacher's file beside :data:`EXERCISES`):
    none of the file's may have a name of theirs, and the result holds both, theirs first.

    Returns
    -------
    Mapping of str -> Exercise
        Read-only, in the file's order (after ``beside``'s).

    Raises
    ------
    ExerciseError
        For the first fault, naming the file, the exercise and the key; for an exercise named
        like one of ``beside``.
    """
    if source is None:
        text, label = resources.files(__package__).joinpath("exercises.toml").read_text("utf-8"), \
            "exercises.toml"
    elif isinstance(source, str) and "\n" in source:
        text, label = source, "<text>"
    else:
        label = os.fspath(source)
        try:
            with open(label, "rb") as fh:
                data = fh.read(MAX_ROSTER_BYTES + 1)
            text = data.decode("utf-8-sig")
        except (OSError, UnicodeDecodeError) as exc:
            raise ExerciseError(f"cannot be read ({getattr(exc, 'strerror', None) or exc})",
                                source=label) from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ExerciseError(f"not valid TOML ({exc})", source=label) from None
    own = _parse_exercises(raw, label)
    if beside is None:
        return MappingProxyType(own)
    clash = next((n for n in own if n in beside), None)
    if clash is not None:
        raise ExerciseError(f"also the name of one of {', '.join(beside)}: give yours another name",
                            exercise=clash, source=label)
    return MappingProxyType({**beside, **own})


#: Name -> Exercise (read-only), from the package's exercises.toml.
EXERCISES = load_exercises()


def get_exercise(name, exercises=None):
    """One exercise by name (of ``exercises``, default :data:`EXERCISES`); the error lists the
    exercises that exist."""
    exercises = EXERCISES if exercises is None else exercises
    try:
        return exercises[name]
    except (KeyError, TypeError):
        raise ParameterError("exercise", name, "one of " + ", ".join(exercises)) from None


# --- the teacher's sheets ----------------------------------------------------------------------------
def read_roster(source):
    """Read a class roster: a CSV file with a header holding ``student_id`` (other columns, such
    as ``name``, allowed).

    Returns
    -------
    tuple of dict
        One per student, column -> text (stripped), in the file's order.

    Raises
    ------
    ParameterError
        One line naming the roster and the first bad row (its number among the data rows and its
        line in the file): unreadable, not UTF-8, no ``student_id`` column, a row with another
        number of fields than the header, an empty id, an id with characters unsafe in a link
        (:data:`STUDENT_ID_PATTERN`), an id twice (letter case aside: the pages are files named
        by the id), no student, more than :data:`MAX_ROSTER_ROWS`.
    """
    label = os.fspath(source)
    try:
        with open(label, "rb") as fh:
            data = fh.read(MAX_ROSTER_BYTES + 1)
    except OSError as exc:
        raise ParameterError("roster", label, "a readable CSV file",
                             exc.strerror or str(exc)) from None
    if len(data) > MAX_ROSTER_BYTES:
        raise ParameterError("roster", label, f"at most {MAX_ROSTER_BYTES} bytes")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise ParameterError("roster", label, "a text file (UTF-8)", f"line {line} is not UTF-8") from None
    if "\0" in text:
        raise ParameterError("roster", label, "a text file, not binary")

    def err(allowed, detail=""):
        return ParameterError("roster", label, allowed, detail)

    reader = csv.reader(io.StringIO(text, newline=""))
    header = None
    rows, seen = [], {}
    try:
        for fields in reader:
            line = reader.line_num
            if not any(f.strip() for f in fields):
                continue
            if header is None:
                header = [f.strip() for f in fields]
                if "student_id" not in header:
                    raise err("a CSV whose header has a student_id column",
                              f"line {line}: the header is {','.join(header)[:80]!r}")
                col = header.index("student_id")
                continue
            k = len(rows) + 1
            where = f"row {k} (line {line})"
            if len(rows) >= MAX_ROSTER_ROWS:
                raise err(f"at most {MAX_ROSTER_ROWS} students", f"{where} is one more")
            if len(fields) != len(header):
                raise err(f"{len(header)} comma-separated fields per row, as the header",
                          f"{where} has {len(fields)}")
            sid = fields[col].strip()
            if not sid:
                raise err("a student_id in every row", f"{where}: student_id is empty")
            if not STUDENT_ID_PATTERN.fullmatch(sid):
                raise err("student ids of 1 to 64 ASCII letters, digits, '.', '_' and '-', "
                          "starting with a letter or digit",
                          f"{where}: student_id = {sid[:40]!r}")
            if sid.lower() in seen:
                raise err("each student_id once (letter case aside)",
                          f"{where}: {sid!r} is also row {seen[sid.lower()]}")
            seen[sid.lower()] = k
            rows.append({h: f.strip() for h, f in zip(header, fields)})
    except csv.Error as exc:
        raise err("a CSV file", f"line {reader.line_num}: {exc}") from None
    if header is None:
        raise err("a CSV with a header line holding student_id", "the file is empty")
    if not rows:
        raise err("at least one student", "the file has a header and no row")
    return tuple(rows)


def exercise_link(base_url, exercise, student_id):
    """The student's link: ``BASE/?exercise=NAME&student=ID``."""
    return base_url.rstrip("/") + "/?" + urlencode({"exercise": exercise, "student": student_id})


def _check_base_url(url):
    parts = urlsplit(url) if isinstance(url, str) else None
    if parts is None or parts.scheme not in ("http", "https") or not parts.netloc or parts.query \
            or parts.fragment or re.search(r"[\s\"'<>\\]", url):
        raise ParameterError("base_url", url, "an http:// or https:// address without query, "
                             "fragment, spaces or quotes (e.g. https://rpam.example.org/explorer)")
    return url


_CSS = """
body { font-family: system-ui, sans-serif; margin: 1.5cm; color: #111; }
.sheet { break-inside: avoid; margin-bottom: 1.5cm; }
.student + .student { break-before: page; page-break-before: always; }
.sheet + .sheet { break-before: page; page-break-before: always; }
h1 { font-size: 1.3em; margin: 0 0 .3em; }
.who { font-size: 1.1em; margin: 0 0 .8em; }
.question { font-size: 1.1em; line-height: 1.45; }
.qr svg { width: 4.2cm; height: 4.2cm; }
.link { font-family: monospace; word-break: break-all; }
.answer { margin-top: 1.2em; border-top: 1px solid #999; padding-top: .5em; }
@media print { body { margin: 0; } a { color: inherit; text-decoration: none; } }
"""


def _qr_svg(link):
    import segno

    # a viewBox and no size: the stylesheet sets the printed size (4.2 cm, about 1 mm a module)
    return segno.make_qr(link, error="m").svg_inline(omitsize=True, title=None, desc=None)


def _sheet_html(variant, link, record_name):
    e = html.escape
    unit = variant.unit
    if variant.kind == "choice":
        ask = "Answer with one model name: " + e(", ".join(variant.choices)) + "."
    else:
        u = {"-": "a pure number (no unit)", "deg": "degrees"}.get(unit, e(unit))
        ask = (f"Answer in {u}, to within {variant.tolerance:g}"
               + ("" if unit == "-" else (" deg" if unit == "deg" else f" {e(unit)}")) + ".")
    record = ""
    if record_name:
        record = (f'<p class="record">Your data: <code>{e(record_name)}</code> '
                  "(also downloadable from your link).</p>")
    return (f'<section class="sheet" data-exercise="{e(variant.exercise)}" '
            f'data-student="{e(variant.student_id)}">'
            f"<h1>{e(variant.title)}</h1>"
            f'<p class="question">{e(variant.question)}</p>{record}'
            f'<div class="qr" data-link="{e(link)}">{_qr_svg(link)}</div>'
            f'<p class="link"><a href="{e(link)}">{e(link)}</a></p>'
            f'<p class="answer">{ask} Open the link, answer in the explorer.</p></section>')


def _page(title, body):
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{_CSS}</style></head>"
            f"<body>{body}</body></html>\n")


def _student_html(row, sheets):
    e = html.escape
    who = e(row["student_id"]) + (f" — {e(row['name'])}" if row.get("name") else "")
    return (f'<div class="student" data-student="{e(row["student_id"])}">'
            f'<p class="who">Student: {who}</p>' + "".join(sheets) + "</div>")


def write_sheets(exercises, roster, out, *, base_url="http://localhost:5006/"):
    """Write the teacher's printable sheets and answer key.

    Parameters
    ----------
    exercises : Exercise or sequence of Exercise
    roster : str, path-like or sequence of dict
        A roster file (:func:`read_roster`) or its rows.
    out : str or path-like
        The folder (made if missing). It receives ``students/ID.html`` (one page per student:
        each exercise's question, link as text and as a QR code, an inline SVG), ``all.html``
        (every student's page, a page break between them), ``key.csv`` (exercise, student_id,
        the varied quantities, answer, unit, tolerance) and, for an exercise with a record,
        ``records/NAME-ID.csv``.
    base_url : str
        The explorer's address; a link is ``BASE/?exercise=NAME&student=ID``.

    Returns
    -------
    list of str
        The files written. Everything is computed before the first file is written, and each
        file is written through a temporary name and renamed: a bad roster or base URL writes
        nothing.
    """
    from .._solving.result import write_text_atomic

    if isinstance(exercises, Exercise):
        exercises = [exercises]
    exercises = list(exercises)
    base_url = _check_base_url(base_url)
    rows = read_roster(roster) if isinstance(roster, (str, os.PathLike)) else tuple(roster)
    for k, row in enumerate(rows, 1):
        check_student_id(row.get("student_id"), name=f"roster row {k}: student_id")
    files = {}
    quantity_names = []
    for ex in exercises:
        for qn in ex.vary:
            if qn not in quantity_names:
                quantity_names.append(qn)
    key = io.StringIO()
    w = csv.writer(key, lineterminator="\n")
    w.writerow(["exercise", "student_id", *quantity_names, "answer", "unit", "tolerance"])
    pages = []
    for row in rows:
        sid = row["student_id"]
        sheets = []
        for ex in exercises:
            v = ex.variant(sid)
            link = exercise_link(base_url, ex.name, sid)
            record_name = None
            if v.has_record:
                record_name = f"records/{ex.name}-{sid}.csv"
                files[record_name] = v.record_csv()
            sheets.append(_sheet_html(v, link, record_name))
            w.writerow([ex.name, sid, *(_cell(v.values.get(qn)) for qn in quantity_names),
                        _cell(v.answer), v.unit, "" if v.tolerance is None else repr(v.tolerance)])
        page = _student_html(row, sheets)
        pages.append(page)
        title = ", ".join(ex.title for ex in exercises)
        files[f"students/{sid}.html"] = _page(f"{sid}: {title}"[:200], page)
    files["all.html"] = _page("rpam exercises: " + ", ".join(ex.name for ex in exercises), "".join(pages))
    files["key.csv"] = key.getvalue()
    out = os.fspath(out)
    written = []
    for sub in ("students", "records"):
        if any(f.startswith(sub + "/") for f in files):
            os.makedirs(os.path.join(out, sub), exist_ok=True)
    for rel, text in files.items():
        path = os.path.join(out, *rel.split("/"))
        write_text_atomic(path, text)
        written.append(path)
    return written


def _cell(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v)
