"""A student's exercise in Debian's Chromium (issue 35 items 2 and 4): the student opens their
link, answers wrong then right and sees the feedback (the hint after the wrong answer), on a
desktop and at a phone's 390×844; the answers reach the teacher's page; a bad link is one
line in the page, the explorer as usual."""

from __future__ import annotations

import importlib.util
import re
import urllib.request
from pathlib import Path

import pytest

import rpam
from pagekit import Watch, texts, url_params

pytestmark = pytest.mark.browser

READY = """() => window.Bokeh && Bokeh.documents.length &&
  !!Bokeh.documents[0].get_model_by_name('theta-double-shearing') &&
  Bokeh.documents[0].get_model_by_name('theta-double-shearing').data.ys.length > 0"""
TOKEN = "browser-teacher-token-0123"


def _served():
    spec = importlib.util.spec_from_file_location("rpam_exercise_served", Path(__file__).with_name("served.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


served = _served()


@pytest.fixture(scope="module")
def class_server(tmp_path_factory):
    db = tmp_path_factory.mktemp("answers") / "class.sqlite3"
    s = served.start_server(env={"RPAM_ANSWERS": "1", "RPAM_ANSWERS_DB": str(db),
                                 "RPAM_TEACHER_TOKEN": TOKEN})
    yield s
    served.stop_server(s)


def feedback(page):
    return " ".join(texts(page.locator(".rpam-exercise-feedback")))


def answer(page, text):
    before = feedback(page)
    box = page.locator(".rpam-exercise-answer input").first
    box.fill(text)
    page.locator(".rpam-exercise-check button").first.click()
    for _ in range(100):  # the feedback's text, once it has come (at most 20 s)
        page.wait_for_timeout(200)
        now = feedback(page)
        if now != before and ("✓" in now or "✗" in now):
            return now
    raise AssertionError(f"no feedback after {text!r}: {feedback(page)!r}")


def wrong_then_right(page, student):
    v = rpam.get_exercise("lock-phi").variant(student)
    question = " ".join(texts(page.locator(".rpam-exercise-text")))
    assert f"{v.values['b']:.3f}" in question and student in question
    first = answer(page, f"{v.answer - 2:.3f}")
    assert "Not yet: 2 deg too low" in first and v.hints[0][:25] in first and v.hints[1][:25] not in first
    assert f"{v.answer:.3f}" not in first  # rpam's value not shown
    second = answer(page, f"{v.answer + 0.04:.4f}")
    assert "Right" in second and "Not yet" not in second
    return v


def teacher_rows(server, student):
    with urllib.request.urlopen(server.url + f"teacher?token={TOKEN}", timeout=60) as r:
        page = r.read().decode()
    m = re.search(rf'<tr data-student="{student}"><td>{student}</td><td>(\d+)</td><td class="(\w+)"', page)
    return m and (int(m.group(1)), m.group(2))


def test_a_student_answers_wrong_then_right(page, class_server, artifacts):
    watch = Watch(page, class_server)
    page.goto(class_server.url + "?exercise=lock-phi&student=b.smith")
    page.wait_for_function(READY, timeout=30000)
    v = rpam.get_exercise("lock-phi").variant("b.smith")
    # the explorer set up as the question says: A and omega of the student's b
    page.wait_for_function("() => location.search.includes('student=')", timeout=10000)
    p = url_params(page)
    assert (p["exercise"], p["student"]) == ("lock-phi", "b.smith")
    assert float(p["A"]) == pytest.approx(float(v.settings["A"])) and p["models"] == "double-shearing"
    wrong_then_right(page, "b.smith")
    page.screenshot(path=str(artifacts / "exercise-desktop.png"), full_page=True)
    assert teacher_rows(class_server, "b.smith") == (2, "right")
    assert not watch.errors and not watch.external()


def test_the_same_on_a_phone(browser, class_server, artifacts):
    ctx = browser.new_context(viewport={"width": 390, "height": 844}, has_touch=True, is_mobile=True,
                              device_scale_factor=2)
    page = ctx.new_page()
    try:
        watch = Watch(page, class_server)
        page.goto(class_server.url + "?exercise=lock-phi&student=s02")
        page.wait_for_function(READY, timeout=30000)
        page.wait_for_timeout(800)
        box = page.locator(".rpam-exercise-answer input").first
        box.scroll_into_view_if_needed()
        bb = box.bounding_box()
        assert bb and bb["x"] >= 0 and bb["x"] + bb["width"] <= 390  # the answer box fits the width
        wrong_then_right(page, "s02")
        width = page.evaluate("() => document.documentElement.scrollWidth")
        page.screenshot(path=str(artifacts / "exercise-phone.png"), full_page=True)
        assert width <= 390, f"the page scrolls sideways: {width} px wide"
        assert teacher_rows(class_server, "s02") == (2, "right")
        assert not watch.errors
    finally:
        ctx.close()


def test_a_bad_link_is_one_line_and_the_explorer_as_usual(page, class_server):
    page.goto(class_server.url + "?exercise=nope&student=s01")
    page.wait_for_function(READY, timeout=30000)
    line = " ".join(texts(page.locator(".rpam-exercise-error")))
    assert "exercise = 'nope' from the link is not an exercise: one of lock-phi" in line
    assert page.locator(".rpam-exercise-answer").count() == 0
