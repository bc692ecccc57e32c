"""rpam._teaching.tours: the guided tours of the paper's figures, and every claim they make."""

import dataclasses
import math
import re
import string
import tomllib
from importlib import resources
from pathlib import Path

import pytest

import rpam
from rpam._teaching import tours as T

RAW = tomllib.loads(resources.files("rpam._teaching").joinpath("tours.toml").read_text("utf-8"))
STEPS = [s for tour in T.TOURS.values() for s in tour.steps]
IDS = [f"{s.tour}-{s.index}" for s in STEPS]

#: The digits a template may hold outside its placeholders: figure names, equation and
#: section numbers (written out here, independently of rpam._teaching.tours.ALLOWED_DIGITS).
WHITELIST = re.compile(r"Fig ?[0-9]+[ab]?|\([0-9]{1,2}[a-z]?\)|§[0-9](?:\.[0-9])?")


def _literal_digits(template):
    """Digits of ``template`` outside its {placeholders}, once the whitelist is removed."""
    out = []
    for literal, _field, _spec, _conv in string.Formatter().parse(template):
        out += re.findall(r"[0-9]", WHITELIST.sub("", literal))
    return out


# --- the tours as data ----------------------------------------------------------------------------
def test_every_figure_has_a_short_tour():
    for name in ("fig2a", "fig2b", "fig3", "fig4a", "fig4b", "fig5", "fig6"):
        tour = T.TOURS[name]
        assert 3 <= len(tour) <= 6
        assert tour.figure == rpam.PRESETS[name]["title"]
        assert [s.index for s in tour] == list(range(1, len(tour) + 1))
    assert set(T.TOURS) <= set(rpam.PRESETS)
    assert list(T.TOURS) == list(RAW)


def test_tours_are_immutable():
    tour = T.TOURS["fig2b"]
    step = tour[0]
    with pytest.raises(dataclasses.FrozenInstanceError):
        tour.title = "x"
    with pytest.raises(dataclasses.FrozenInstanceError):
        step.title = "x"
    with pytest.raises(TypeError):
        step.parameters["phi"] = 1.0
    with pytest.raises(TypeError):
        step.claim.args["model"] = "coaxial"
    with pytest.raises(TypeError):
        T.TOURS["x"] = tour
    assert isinstance(tour.steps, tuple)


def test_tours_toml_is_package_data():
    """tours.toml ships with the package: pyproject's package-data globs cover it."""
    root = Path(__file__).resolve().parents[3]
    pyproject = tomllib.loads((root / "pyproject.toml").read_text("utf-8"))
    globs = pyproject["tool"]["setuptools"]["package-data"]["rpam"]
    assert any(Path("_teaching/tours.toml").match(g) for g in globs)
    assert resources.files("rpam._teaching").joinpath("tours.toml").is_file()


@pytest.mark.parametrize("step", STEPS, ids=IDS)
def test_templates_have_no_typed_numbers(step):
    """Every number a claim states is a placeholder: the raw templates hold no digit but
    figure, equation and section numbers (and the loader says the same)."""
    raw = RAW[step.tour]["steps"][step.index - 1]
    for key, template in (("claim.text", raw["claim"]["text"]), ("look", raw["look"]),
                          ("title", raw["title"])):
        assert _literal_digits(template) == [], (key, template)
        assert T.template_digits(template) == []
    assert step.claim.text == raw["claim"]["text"]
    fields = [f for _, f, _, _ in string.Formatter().parse(step.claim.text) if f]
    assert fields, "a claim states at least one computed value"


def test_tour_titles_and_intros_have_no_typed_numbers():
    for name, tour in RAW.items():
        for key in ("title", "intro"):
            assert _literal_digits(tour[key]) == [], (name, key)


def test_whitelist_is_small():
    assert _literal_digits("Fig 2b, eqs (28) and (34b), §4.4") == []
    assert _literal_digits("at φ = 20° it locks") == ["2", "0"]
    assert T.template_digits("Fig 2b (28) §4.6 {x:.3f}") == []
    assert T.template_digits("i = -25 deg") != []


# --- the parameters -------------------------------------------------------------------------------
ALLOWED = {"models", "phi", "h", "theta0", "A", "omega", "duration", "t_end", "rotation",
           "family", "values", "x_axis", "window"}


@pytest.mark.parametrize("step", STEPS, ids=IDS)
def test_step_parameters_are_explorer_inputs(step):
    p = T.step_parameters(step)
    assert set(p) == ALLOWED
    assert set(step.sets) <= set(T.STEP_KEYS)
    assert all(m in rpam.MODELS for m in p["models"])
    assert p["x_axis"] in ("t", "theta_D") and p["duration"] in ("t_end", "rotation")
    assert p["family"] in (None, *rpam._teaching.explore.FAMILY_PARAMETERS)
    kw = T.step_explore_kwargs(step)
    view = rpam.explore(**kw)  # rpam.explore itself accepts them (not the tours' cache)
    assert view.models == tuple(p["models"])
    assert view.family == p["family"] and view.values == tuple(p["values"])
    if p["duration"] == "rotation":
        assert float(rpam.rotation_of(view.flow)[-1]) == pytest.approx(p["rotation"], rel=1e-9)
    else:
        assert view.params["t_end"] == p["t_end"]


def test_parameters_start_from_a_preset_then_override():
    tour = T.TOURS["fig2b"]
    first = T.step_parameters(tour[0])
    pre = rpam.PRESETS["fig2b"]
    assert first["models"] == tuple(pre["models"]) and first["family"] == "phi"
    assert first["values"] == tuple(pre["values"]) and first["A"] == pre["A"]
    assert first["A"] == pytest.approx(0.04 * math.pi) and first["theta0"] == 45.0
    third = T.step_parameters(tour[2])  # overrides values and duration, keeps the rest
    assert third["values"] == (22.5, 22.7) and third["duration"] == "rotation"
    assert third["rotation"] == 2160.0 and third["x_axis"] == "theta_D"
    assert third["family"] == "phi" and third["models"] == first["models"]
    fourth = T.step_parameters(tour[3])  # preset = "fig2b" starts over
    assert fourth["values"] == first["values"] and fourth["duration"] == "t_end"
    # Fig 6 gives a range of phi: its tour sets one, and the window of the preset
    six = T.step_parameters(T.TOURS["fig6"][0])
    assert six["phi"] == 35.0 and six["window"] == (120.0, 720.0) and six["t_end"] == 40.0


# --- the claims, evaluated through rpam ------------------------------------------------------------
@pytest.mark.parametrize("step", STEPS, ids=IDS)
def test_every_claim_holds(step):
    c = T.evaluate(step)
    assert isinstance(c, T.Claim) and c.kind == step.claim.kind
    assert c.holds is True, c.text
    assert "{" not in c.text and "}" not in c.text
    assert re.search(r"[0-9]", c.text), "the numbers are filled in"
    assert T.evaluate(step) is c  # cached within the process


def test_claim_kinds_are_all_used():
    used = {s.claim.kind for s in STEPS}
    for kind in ("classify", "where", "mean_i", "lock_threshold", "band", "cosserat_real",
                 "calibrate_h"):
        assert kind in used


def test_claims_state_rpams_numbers():
    """The filled numbers are rpam's: spot checks against rpam's own functions."""
    c = T.evaluate(T.TOURS["fig2b"][1])  # lock_threshold
    b = 0.04 / 0.1
    a_c = rpam.lock_boundary(b)
    assert c.values["a_c"] == a_c
    assert c.values["threshold"] == pytest.approx(math.degrees(math.asin(b / a_c)), abs=1e-12)
    assert f"{c.values['threshold']:.2f}" in c.text and "22.61" in c.text
    w = T.evaluate(T.TOURS["fig4a"][2])  # where
    assert w.values["rho"] == rpam.where("revised-double-shearing", phi=35, h=2.0).rho
    cal = T.evaluate(T.TOURS["fig6"][0])
    assert cal.values["h"] == pytest.approx(rpam.calibrate_h(35, -25).h, rel=1e-12)
    assert f"{cal.values['h']:.3f}" in cal.text
    real = T.evaluate(T.TOURS["fig5"][0])
    assert real.values["phi_max"] == pytest.approx(30.0, abs=1e-9)


def test_evaluate_tour_in_order():
    claims = T.evaluate_tour("fig4b")
    assert [c.kind for c in claims] == [s.claim.kind for s in T.TOURS["fig4b"]]
    assert T.evaluate_tour(T.TOURS["fig4b"]) == claims


def test_get_tour_names_the_tours():
    assert T.get_tour("fig3") is T.TOURS["fig3"]
    with pytest.raises(rpam.ParameterError) as e:
        T.get_tour("fig9")
    assert "fig2b" in str(e.value)


# --- a claim can fail, and a broken file names its step --------------------------------------------
MINIMAL = """
[fig4b]
title = "Test tour"
intro = "A tour for the tests."

[[fig4b.steps]]
title = "First"
look = "Look at h = {values[0]:g}."
[fig4b.steps.claim]
kind = "classify"
model = "revised-double-shearing"
at = 2.0
expect = "locked"
text = "At h = {at:g} it is {state}."

[[fig4b.steps]]
title = "Second"
look = "Same."
set = { phi = 30.0 }
[fig4b.steps.claim]
kind = "where"
model = "revised-double-shearing"
at = 1.0
expect = "slipping"
text = "rho = {rho:.3f}."

[[fig4b.steps]]
title = "Third"
look = "Same."
[fig4b.steps.claim]
kind = "mean_i"
model = "revised-double-shearing"
at = [2.0, 5.0]
between = ["-45", "0"]
text = "{mean_i[0]:.1f} and {mean_i[1]:.1f}."
"""


def test_minimal_tour_loads_and_inherits():
    tours = T.load_tours(MINIMAL)
    s1, s2, s3 = tours["fig4b"].steps
    assert s1.look == "Look at h = 0.5."
    assert s2.parameters["phi"] == 30.0 and s3.parameters["phi"] == 30.0  # from the step before
    assert s1.parameters["phi"] == 35.0
    assert T.evaluate(s1).holds and T.evaluate(s2).holds and T.evaluate(s3).holds


def test_a_false_claim_does_not_hold():
    text = MINIMAL.replace('at = 2.0\nexpect = "locked"', 'at = 1.0\nexpect = "locked"')
    c = T.evaluate(T.load_tours(text)["fig4b"][0])
    assert c.holds is False and c.text == "At h = 1 it is slipping."
    text = MINIMAL.replace('between = ["-45", "0"]', 'between = ["-10", "0"]')
    assert T.evaluate(T.load_tours(text)["fig4b"][2]).holds is False


BROKEN = [
    # (replace this, with this, step, key, words of the message)
    ('set = { phi = 30.0 }', 'set = { phi = 130.0 }', 2, "set.phi", "phi"),
    ('set = { phi = 30.0 }', 'set = { A = 0.1 }', 2, "set.A", "A_pi"),
    ('set = { phi = 30.0 }', 'set = { family_values = [1.0] }', 2, "set.family_values", "values"),
    ('set = { phi = 30.0 }', 'set = { models = ["spencer"] }', 2, "set.models", "spencer"),
    ('set = { phi = 30.0 }', 'set = { x_axis = "E" }', 2, "set.x_axis", "theta_D"),
    ('set = { phi = 30.0 }', 'set = { family = "A" }', 2, "set.family", "theta0"),
    ('kind = "where"', 'kind = "guess"', 2, "claim.kind", "classify"),
    ('text = "rho = {rho:.3f}."', 'text = "rho = {rho:.3f} < 1."', 2, "claim.text", "typed number"),
    ('text = "rho = {rho:.3f}."', 'text = "rho = {rhoo:.3f}."', 2, "claim.text", "rhoo"),
    ('text = "rho = {rho:.3f}."', 'text = "rho = {0}."', 2, "claim.text", "named"),
    ('at = 1.0\nexpect = "slipping"', 'at = 1.25\nexpect = "slipping"', 2, "claim.at", "1.25"),
    ('at = 1.0\nexpect = "slipping"', 'at = 1.0\nexpect = "stuck"', 2, "claim.expect", "locked"),
    ('model = "revised-double-shearing"\nat = 1.0', 'model = "cosserat"\nat = 1.0', 2,
     "claim.model", "rate model"),
    ('between = ["-45", "0"]', 'between = ["-45", "__import__(\'os\')"]', 3, "claim.between",
     "expression"),
    ('between = ["-45", "0"]', 'between = ["-45", "0"]\nwindow = [360.0, 120.0]', 3,
     "claim.window", "low < high"),
    ('between = ["-45", "0"]', 'between = ["-45", "0"]\ncolour = "red"', 3, "claim.colour",
     "argument"),
    ('look = "Look at h = {values[0]:g}."', 'look = "Look at h = 2."', 1, "look", "typed number"),
    ('title = "Second"', 'title = "Second"\ncolour = "red"', 2, "colour", "claim"),
]


@pytest.mark.parametrize("old, new, step, key, words", BROKEN, ids=[b[3] for b in BROKEN])
def test_broken_toml_names_the_step(old, new, step, key, words):
    assert old in MINIMAL
    with pytest.raises(T.TourError) as e:
        T.load_tours(MINIMAL.replace(old, new, 1))
    msg = str(e.value)
    assert e.value.tour == "fig4b" and e.value.step == step and e.value.key == key
    assert "tour 'fig4b'" in msg and f"step {step}" in msg and repr(key) in msg
    assert words in msg


def test_broken_tour_level():
    with pytest.raises(T.TourError, match="fig9"):
        T.load_tours(MINIMAL.replace("[fig4b]", "[fig9]", 1))
    short = MINIMAL.split("[[fig4b.steps]]")
    with pytest.raises(T.TourError, match="3 to 6") as e:
        T.load_tours("[[fig4b.steps]]".join(short[:3]))
    assert e.value.key == "steps"
    with pytest.raises(T.TourError, match="not valid TOML"):
        T.load_tours("[fig4b\n")
    with pytest.raises(T.TourError) as e:
        T.load_tours(MINIMAL.replace('kind = "classify"\n', "", 1))
    assert e.value.step == 1 and e.value.key == "claim.kind"
    # Fig 6 gives a range of phi: a step from it must set one
    six = MINIMAL.replace("[fig4b", "[fig6").replace("[[fig4b", "[[fig6")
    with pytest.raises(T.TourError, match="range of phi") as e:
        T.load_tours(six)
    assert e.value.tour == "fig6" and e.value.step == 1


def test_evaluation_error_names_the_step():
    """rpam refusing a claim's computation (here: a window beyond the run) names the step."""
    text = MINIMAL.replace('between = ["-45", "0"]', 'between = ["-45", "0"]\nwindow = [120.0, 900.0]')
    step = T.load_tours(text)["fig4b"][2]
    with pytest.raises(T.TourError) as e:
        T.evaluate(step)
    assert e.value.step == 3 and "window" in str(e.value)
