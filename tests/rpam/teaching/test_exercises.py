"""rpam._teaching.exercises: every exercise's answer against rpam for many students, the variants'
stability, the templates, the answers' checking and the loader's refusals."""

import ast
import dataclasses
import math
import re
import string
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

import rpam
from rpam._teaching import exercises as X

ROOT = Path(__file__).resolve().parents[3]
RAW = tomllib.loads(resources.files("rpam._teaching").joinpath("exercises.toml").read_text("utf-8"))
IDS = [f"s{k:03d}" for k in range(50)]
NAMES = list(rpam.EXERCISES)

# the digits a template may hold (figure, equation and section numbers), written out in the
# tours' test independently of rpam's own check
from .test_tours import _literal_digits  # noqa: E402
from ..._exercises import OWN  # noqa: E402


@pytest.fixture(scope="module")
def variants():
    return {name: [rpam.get_exercise(name).variant(s) for s in IDS] for name in NAMES}


# --- the exercises as data ----------------------------------------------------------------------------
def test_at_least_six_exercises_cover_the_paper():
    comps = {ex.computation for ex in rpam.EXERCISES.values()}
    assert {"lock_phi", "revised_mean_i", "calibrate_h", "which_model", "exceed_time"} <= comps
    assert comps & {"dilatant_eps_v", "simple_shear_i"}
    assert len(rpam.EXERCISES) >= 6 and list(rpam.EXERCISES) == list(RAW)
    assert set(comps) <= set(rpam.COMPUTATIONS)


def test_exercises_are_immutable_and_package_data():
    ex = rpam.get_exercise("lock-phi")
    with pytest.raises(dataclasses.FrozenInstanceError):
        ex.title = "x"
    with pytest.raises(TypeError):
        rpam.EXERCISES["x"] = ex
    v = ex.variant("s01")
    with pytest.raises(TypeError):
        v.values["b"] = 1.0
    with pytest.raises(TypeError):
        v.settings["phi"] = "1"
    globs = tomllib.loads((ROOT / "pyproject.toml").read_text("utf-8"))["tool"]["setuptools"][
        "package-data"]["rpam"]
    assert any(Path("_teaching/exercises.toml").match(g) for g in globs)


@pytest.mark.parametrize("name", NAMES)
def test_templates_have_no_typed_numbers(name):
    raw = RAW[name]
    for key, text in [("title", raw["title"]), ("question", raw["question"])] + [
            (f"hints[{k}]", h) for k, h in enumerate(raw["hints"])]:
        assert _literal_digits(text) == [], (key, text)
        assert X.template_digits(text) == []
    fields = [f for _, f, _, _ in string.Formatter().parse(raw["question"]) if f]
    assert set(raw["vary"]) - {"model", "h"} <= set(fields), "the question shows what varies"


def test_the_loader_refuses_a_typed_digit():
    text = _one("lock-phi").replace("Below which", "Below which of the values near twenty-2")
    with pytest.raises(X.ExerciseError, match="typed number.*2"):
        rpam.load_exercises(text)


def test_the_whitelist_is_small():
    assert _literal_digits("eq (8), Fig 2b, §4.6") == []
    assert _literal_digits("at φ = 20° it locks") == ["2", "0"]


@pytest.mark.parametrize("name", NAMES)
def test_same_student_same_variant_two_students_differ(name, variants):
    ex = rpam.get_exercise(name)
    a, b = ex.variant("s001"), X._variant.__wrapped__(ex, "s001")  # kept, and made afresh
    assert a is not b and ex.variant("s001") is a
    for f in ("question", "values", "answer", "settings", "seed", "hints"):
        assert getattr(a, f) == getattr(b, f), f
    if a.has_record:
        assert a.record_csv() == b.record_csv()
    assert ex.variant("s001").values != ex.variant("s002").values
    distinct = {tuple(sorted(v.values.items())) for v in variants[name]}
    assert len(distinct) >= 45, f"{len(distinct)} different variants among {len(IDS)} students"
    answers = {round(v.answer, 9) if v.kind == "number" else v.answer for v in variants[name]}
    assert len(answers) >= (3 if ex.kind == "choice" else 40)


def test_the_draw_is_pinned():
    """SHA-256 of the exercise, the id and the quantity, not Python's hash nor numpy's streams:
    the variants of a class are the same on every machine, in every process, next year."""
    assert dict(rpam.get_exercise("lock-phi").variant("s01").values) == {"b": 0.708}
    assert dict(rpam.get_exercise("mean-i-revised").variant("s01").values) == {"phi": 44.0, "h": 2.1}
    assert rpam.student_seed("lock-phi", "s01") == int.from_bytes(
        __import__("hashlib").sha256("rpam-exercise\0lock-phi\0s01\0".encode()).digest()[:8], "big")
    assert rpam.student_seed("lock-phi", "s01") != rpam.student_seed("lock-phi", "s02")
    assert rpam.student_seed("lock-phi", "s01") != rpam.student_seed("mean-i-revised", "s01")


@pytest.mark.parametrize("name", NAMES)
def test_values_lie_on_their_grid_and_are_shown_as_drawn(name, variants):
    ex = rpam.get_exercise(name)
    for v in variants[name]:
        shown = [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?", v.question)]
        for q, val in v.values.items():
            spec = ex.vary[q]
            if "choices" in spec:
                assert val in spec["choices"]
                # the question does not show the generating model's name
                assert "{" + q not in RAW[name]["question"] + "".join(RAW[name]["hints"])
                continue
            assert spec["min"] <= val <= spec["max"]
            k = (val - spec["min"]) / spec["step"]
            assert abs(k - round(k)) < 1e-6
            if "{" + q in RAW[name]["question"]:
                assert val in shown, (q, val, v.question)


# --- every answer, against rpam ---------------------------------------------------------------------
def _field(v):
    q = v.quantities()
    return q, q["A"], q["omega"]


def test_lock_phi_against_rpam(variants):
    for v in variants["lock-phi"]:
        q, A, omega = _field(v)
        assert A / omega == pytest.approx(v.values["b"], rel=1e-12)
        assert v.answer == pytest.approx(math.degrees(math.asin(v.values["b"] / rpam.lock_boundary(v.values["b"]))),
                                         rel=1e-12)
        d = v.tolerance / 2
        assert rpam.where("double-shearing", phi=v.answer - d, A=A, omega=omega).state == "locked"
        assert rpam.where("double-shearing", phi=v.answer + d, A=A, omega=omega).state == "slipping"
        assert float(v.settings["A"]) == A and float(v.settings["omega"]) == omega


def test_mean_i_revised_against_rpam(variants):
    for v in variants["mean-i-revised"]:
        q, A, omega = _field(v)
        window = (q["window_lo"], q["window_hi"])
        r = rpam.solve("revised-double-shearing", phi=q["phi"], h=q["h"], theta0=q["theta0"], A=A,
                       omega=omega, t_end=rpam.t_end_for_rotation(window[1], omega))
        assert v.answer == rpam.window_mean_i(r, window)
        # another route through rpam agrees far inside the tolerance
        md = rpam.mean_deviation(phi=q["phi"], h=q["h"], theta0=q["theta0"], A=A, omega=omega,
                                 window=window)
        assert abs(md - v.answer) < 0.05 * v.tolerance
        assert rpam.where("revised-double-shearing", phi=q["phi"], h=q["h"], A=A, omega=omega).locked


def test_calibrate_h_against_rpam(variants):
    for v in variants["calibrate-h"][:25]:
        q, A, omega = _field(v)
        window = (q["window_lo"], q["window_hi"])
        c = rpam.calibrate_h(q["phi"], q["i_target"], theta0=q["theta0"], A=A, omega=omega, window=window)
        assert v.answer == c.h
        # the h found gives the target mean i (computed afresh by rpam)
        md = rpam.mean_deviation(phi=q["phi"], h=v.answer, theta0=q["theta0"], A=A, omega=omega,
                                 window=window)
        assert md == pytest.approx(q["i_target"], abs=1e-6)
        # an h off by the tolerance misses the target by a visible amount
        miss = rpam.mean_deviation(phi=q["phi"], h=v.answer + v.tolerance, theta0=q["theta0"], A=A,
                                   omega=omega, window=window)
        assert 0.05 < miss - q["i_target"] < 2.0


def test_which_model_record_and_compare_ranking(variants):
    """The record is rpam's measured CSV; rpam.compare ranks the generating model first for every
    student (50 seeds), and the file says nothing of the model."""
    seen = set()
    for v in variants["which-model"]:
        text = v.record_csv()
        assert "model" not in text.split("t_s,")[0]
        m = rpam.read_measured(text)
        q = v.quantities()
        assert m.n == q["n_points"] and m.kind == "theta_T" and m.sigma is not None
        assert m.loading["A"] == q["A"] and m.loading["omega"] == q["omega"]
        assert m.settings["phi"] == q["phi"] and "model" not in m.settings
        # the noise is the stated size about rpam's curve of the generating model
        kw = {"h": q["h"]} if v.answer == "revised-double-shearing" else {}
        r = rpam.solve(v.answer, phi=q["phi"], theta0=q["theta0"], A=q["A"], omega=q["omega"],
                       t_end=q["t_end"], n_points=int(q["n_points"]), **kw)
        resid = m.values - np.asarray(r.theta_T)
        assert 0.4 * q["sigma"] < resid.std() < 2.0 * q["sigma"] and abs(resid.mean()) < q["sigma"]
        c = rpam.compare(m)
        assert c.fits[0].model == v.answer, (v.student_id, dict(v.values), [f.model for f in c.fits])
        assert c.delta_aic[1] > 10
        seen.add(v.answer)
        assert v.check(c.fits[0].model).right
    assert seen == set(RAW["which-model"]["vary"]["model"]["choices"])


def test_exceed_time_against_rpam(variants):
    for v in variants["exceed-time"]:
        q, A, omega = _field(v)
        t = v.answer
        r = rpam.solve("double-shearing", phi=q["phi"], theta0=q["theta0"], A=A, omega=omega,
                       t_end=t + 0.5, n_points=20001)
        i = np.abs(np.asarray(r.i))
        tt = np.asarray(r.t)
        assert np.all(i[tt < t - 1e-6] <= q["angle"]), "|i| stays below the angle before"
        assert np.any(i[tt > t + 1e-6] > q["angle"])
        at = abs(float(rpam.solve("double-shearing", phi=q["phi"], theta0=q["theta0"], A=A, omega=omega,
                                  t_end=t, n_points=2).i[-1]))
        assert at == pytest.approx(q["angle"], abs=1e-8)
        assert 0 < t < q["t_end"]


def test_dilatant_volume_against_rpam(variants):
    for v in variants["dilatant-volume"]:
        q = v.quantities()
        assert 0 < q["chi"] < q["phi"]
        r = rpam.solve("revised-double-shearing", phi=q["phi"], h=q["h"], chi=q["chi"], theta0=q["theta0"],
                       flow="simple-shear", gamma_dot=q["gamma_dot"], t_end=q["gamma"] / q["gamma_dot"])
        assert v.answer == float(r.eps_v[-1])
        assert v.answer > 10 * v.tolerance  # it dilates, by more than the tolerance
        assert float(v.settings["t_end"]) == q["gamma"] / q["gamma_dot"]
        assert float(v.settings["chi"]) == q["chi"] and v.settings["flow"] == "simple-shear"


def test_simple_shear_i_against_rpam(variants):
    for v in variants["simple-shear-i"]:
        q = v.quantities()
        r = rpam.solve("revised-double-shearing", phi=q["phi"], h=q["h"], theta0=q["theta0"],
                       flow="simple-shear", gamma_dot=q["gamma_dot"], t_end=q["t_end"])
        i = np.asarray(r.i)
        assert v.answer == float(i[-1])
        assert abs(i[-1] - i[len(i) // 2]) < 1e-6, "settled by the end of the run"


# --- the explorer's settings --------------------------------------------------------------------------
def _app_keys():
    tree = ast.parse((ROOT / "app" / "rpam_explorer" / "query.py").read_text("utf-8"))
    env = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Name) and \
                node.targets[0].id in ("NUMBERS", "INTEGERS", "WORDS", "KEYS"):
            src = ast.unparse(node.value)
            env[node.targets[0].id] = eval(src, {"tuple": tuple}, env)  # literals and + of them
    return env["KEYS"]


def test_link_keys_are_the_explorers():
    assert tuple(rpam.LINK_KEYS) == tuple(_app_keys())


@pytest.mark.parametrize("name", NAMES)
def test_settings_are_link_parameters_the_explorer_reads(name, variants):
    from rpam._teaching.explore import FAMILY_PARAMETERS  # noqa: F401  (rpam's own words)

    for v in variants[name][:5]:
        s = dict(v.settings)
        assert s and set(s) <= set(rpam.LINK_KEYS)
        assert all(isinstance(x, str) for x in s.values())
        for m in s.get("models", "").split(","):
            assert m in rpam.MODELS
        for k, x in s.items():
            if k not in ("models", "flow", "shape", "duration", "method", "family", "x_axis",
                         "layout", "values"):
                assert math.isfinite(float(x)), (k, x)
        if "flow" in s:
            assert s["flow"] in rpam.FLOWS
        # what the question says is what the link sets
        q = v.quantities()
        for k in ("phi", "h", "chi", "theta0"):
            if k in s:
                assert float(s[k]) == q[k]
    try:
        import sys
        sys.path.insert(0, str(ROOT / "app"))
        from rpam_explorer import query
    except ImportError:  # pragma: no cover - the explorer is optional
        return
    objects = {"models": list(rpam.MODELS), "flow": list(rpam.FLOWS), "shape": ["triangle", "sine"],
               "duration": ["t_end", "rotation"], "method": ["adaptive", "euler"],
               "family": ["none", "phi", "h", "theta0"], "x_axis": ["t", "theta_D"],
               "layout": ["auto", "wide", "phone"]}
    settings, messages = query.read(variants[name][0].settings, objects)
    assert messages == {} and set(settings) == set(variants[name][0].settings)


# --- checking answers -----------------------------------------------------------------------------------
@pytest.mark.parametrize("name", [n for n in NAMES if rpam.get_exercise(n).kind == "number"])
def test_check_right_and_wrong_answers(name):
    v = rpam.get_exercise(name).variant("s007")
    a, tol = v.answer, v.tolerance
    f = v.check(a)
    assert f.right and f.error == 0 and f.hints == () and f.expected == a
    assert v.check(a + 0.9 * tol).right and v.check(a - 0.9 * tol).right
    assert v.check(f"{a + 0.9 * tol!r}").right
    hi, lo = v.check(a + 1.5 * tol), v.check(a - 3 * tol)
    assert not hi.right and not lo.right
    assert hi.error == pytest.approx(1.5 * tol) and lo.error == pytest.approx(-3 * tol)
    assert "too high" in hi.message and "too low" in lo.message
    if v.unit not in ("-", ""):
        assert v.unit in hi.message
    assert f"{1.5 * tol:.3g}" in hi.message
    assert str(a)[:6] not in hi.message  # rpam's value itself is not told
    assert hi.hints == v.hints and len(v.hints) >= 1
    assert v.check(a + 5 * tol, attempt=1).hints == v.hints[:1]
    assert v.check(a + 5 * tol, attempt=0).hints == ()


@pytest.mark.parametrize("answer", ["abc", "", "   ", None, b"12", [1.0], {"a": 1}, "nan", "NaN", "inf",
                                    "-inf", "1e999", float("nan"), float("inf"), True, "1" * 500,
                                    "'; DROP TABLE answers; --", "\x00", "12..5", "1,2,3", object(), 10**400])
def test_a_non_numeric_answer_gets_a_clear_message(answer):
    v = rpam.get_exercise("lock-phi").variant("s01")
    f = v.check(answer)
    assert isinstance(f, rpam.Feedback) and f.right is False and f.value is None and f.error is None
    assert "not" in f.message and "deg" in f.message
    shown = answer if isinstance(answer, str) else repr(answer)
    assert repr(shown[:40])[1:-1][:20] in f.message or len(shown) > 40


@pytest.mark.parametrize("text,value", [("22.5", 22.5), (" 22.5 ", 22.5), ("22,5", 22.5), ("22.5°", 22.5),
                                        ("22.5 deg", 22.5), ("−3", -3.0), ("+4e1", 40.0), (".5", 0.5),
                                        (7, 7.0), (np.float64(2.5), 2.5)])
def test_numbers_are_read_as_people_write_them(text, value):
    v = rpam.get_exercise("lock-phi").variant("s01")
    assert v.check(text).value == value


def test_a_choice_answer():
    ex = rpam.get_exercise("which-model")
    v = next(ex.variant(s) for s in IDS if ex.variant(s).answer == "double-shearing")
    assert v.unit == "" and v.tolerance is None and v.kind == "choice"
    for a in ("double-shearing", "Double-Shearing", " double shearing ", "double_shearing", "Spencer"):
        assert v.check(a).right, a
    wrong = v.check("cosserat")
    assert not wrong.right and wrong.hints == v.hints and wrong.value == "cosserat"
    for bad in ("mohr", "", 3.5, None, "x" * 1000):
        f = v.check(bad)
        assert not f.right and f.value is None and "coaxial" in f.message
    with pytest.raises(rpam.ParameterError, match="record"):
        rpam.get_exercise("lock-phi").variant("s01").record_csv()


# --- student ids ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("sid", ["s01", "A", "b.smith", "j_doe-7", "x" * 64, "2024-07"])
def test_valid_ids(sid):
    assert rpam.check_student_id(sid) == sid
    rpam.get_exercise("lock-phi").variant(sid)


@pytest.mark.parametrize("sid", ["", "a b", "x/y", "a?b", "a&b", "é", "-a", ".a", "x" * 65, "a\n", None, 5,
                                 "<script>", "a%20"])
def test_invalid_ids(sid):
    with pytest.raises(rpam.ParameterError, match="student_id"):
        rpam.check_student_id(sid)
    with pytest.raises(rpam.ParameterError):
        rpam.get_exercise("lock-phi").variant(sid)


def test_unknown_exercise_lists_them():
    with pytest.raises(rpam.ParameterError, match="lock-phi"):
        rpam.get_exercise("nope")


# --- a teacher's own file -----------------------------------------------------------------------------------
def _one(name):
    """One exercise of the package file as TOML text."""
    text = resources.files("rpam._teaching").joinpath("exercises.toml").read_text("utf-8")
    start = text.index(f"[{name}]")
    nxt = text.find("\n[", start + 1)
    return text[start: nxt if nxt > 0 else None] + "\n"


def test_a_teachers_file(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(OWN, "utf-8")
    own = rpam.load_exercises(path)
    assert list(own) == ["my-lock"]
    v = rpam.get_exercise("my-lock", own).variant("s01")
    assert v.tolerance == 0.25 and 0.5 <= v.values["b"] <= 0.9
    assert v.answer == pytest.approx(math.degrees(math.asin(v.values["b"] / rpam.lock_boundary(v.values["b"]))))
    assert f"{v.values['b']:.2f}" in v.question
    assert rpam.load_exercises(OWN)["my-lock"].variant("s01").values == v.values
    # beside rpam's: both, rpam's first; a name of rpam's refused, naming the file and the exercise
    both = rpam.load_exercises(path, beside=rpam.EXERCISES)
    assert list(both) == [*rpam.EXERCISES, "my-lock"] and both["lock-phi"] is rpam.EXERCISES["lock-phi"]
    with pytest.raises(TypeError):
        both["x"] = None  # read-only
    clash = tmp_path / "clash.toml"
    clash.write_text(OWN.replace("[my-lock]", "[lock-phi]"), "utf-8")
    with pytest.raises(rpam.ExerciseError, match="give yours another name") as exc:
        rpam.load_exercises(clash, beside=rpam.EXERCISES)
    assert exc.value.exercise == "lock-phi" and str(exc.value).startswith(f"{clash}: exercise 'lock-phi': ")
    assert list(rpam.load_exercises(clash)) == ["lock-phi"]  # alone, it is a file like any


@pytest.mark.parametrize("change,match", [
    (("{b:.2f}", "{b:.1f}"), "precision of its step"),
    (("lock_phi", "lock_nothing"), "computation"),
    (("vary.b", "vary.c"), "needs b|quantity of the computation"),
    (("step = 0.05", "step = 0.07"), "divides"),
    (("step = 0.05", "step = -0.05"), "step > 0"),
    (('A = "{A}"', 'A = "{Q}"'), "names no quantity"),
    (('models = "double-shearing"', 'models = "spencer"'), "rpam.MODELS"),
    (("settings = {", "settings = { colour = \"red\","), "link parameters"),
    (('unit = "deg"', 'unit = "furlong"'), "unit"),
    (("tolerance = 0.25", "tolerance = 0"), "tolerance"),
    (('hints = ["Use the lock map."]', "hints = []"), "hint"),
    (("{b:.2f}, below", "{zeta}, below"), "names no quantity"),
    (("[my-lock]", '["my lock"]'), "name of letters"),
    (("title =", "colour = 1\ntitle ="), "one of title"),
    (("Use the lock map.", "Use the lock map at b = 0.5."), "typed number"),
])
def test_the_loader_names_the_fault(change, match):
    text = OWN.replace(*change)
    assert text != OWN
    with pytest.raises(X.ExerciseError, match=match) as exc:
        rpam.load_exercises(text)
    assert "my" in str(exc.value)  # names the exercise


def test_a_question_may_not_show_the_secret():
    text = _one("which-model").replace("Which one?", "Was it {model}?")
    with pytest.raises(X.ExerciseError, match="gives the answer away"):
        rpam.load_exercises(text)


def test_an_unreadable_file_is_an_exercise_error(tmp_path):
    with pytest.raises(X.ExerciseError, match="cannot be read"):
        rpam.load_exercises(tmp_path / "none.toml")
    with pytest.raises(X.ExerciseError, match="not valid TOML"):
        rpam.load_exercises("[a\nb")
