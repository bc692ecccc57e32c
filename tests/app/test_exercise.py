"""The exercise in the explorer (issue 35 item 2), in-process: a link opens the student's
variant set up as rpam's variant.settings say; wrong then right answers and their feedback,
one more hint per attempt, rpam's value only when the teacher says so; hostile answers; the
rate limit; a bad link is one line and the explorer opens as usual; the answers recorded."""

from __future__ import annotations

import re

import pytest

pytest.importorskip("panel")

import rpam  # noqa: E402
from rpam_explorer import Explorer, query  # noqa: E402
from rpam_explorer.serving import answers as answers_db  # noqa: E402
from rpam_explorer.views.exercise import ExerciseView, from_link  # noqa: E402
from .._exercises import OWN  # noqa: E402


def link(exercise, student, **more):
    return {"exercise": [exercise.encode()], "student": [student.encode()],
            **{k: [str(v).encode()] for k, v in more.items()}}


def text_of(html_text):
    return re.sub(r"<[^>]+>", " ", html_text).replace("&#x27;", "'").replace("  ", " ")


@pytest.fixture
def off(monkeypatch):
    """The answers not recorded, the process's choice forgotten before and after."""
    for name in ("RPAM_ANSWERS", "RPAM_DATABASE_URL", "RPAM_TEACHER_TOKEN", "RPAM_EXERCISE_SHOW_ANSWER"):
        monkeypatch.delenv(name, raising=False)
    answers_db.reset()
    yield
    answers_db.reset()


def test_a_link_opens_the_students_variant_set_up_as_its_settings_say(off):
    v = rpam.get_exercise("mean-i-revised").variant("s07")
    ex = Explorer(link("mean-i-revised", "s07"))
    layout = ex.__panel__()
    assert ex.exercise.variant.values == v.values and ex.exercise.variant.answer == v.answer
    # the explorer's settings are those the variant's settings give through the link reader
    want, messages = query.read(v.settings, ex.state.query_objects())
    assert not messages
    got = ex.settings()
    for key, value in want.items():
        key = "family_values" if key == "values" else key
        assert got[key] == (value if not isinstance(value, float) else pytest.approx(value)), key
    assert got["phi"] == v.values["phi"] and got["h"] == v.values["h"]
    # the question is in the Explorer tab, above the plots, with the student's numbers
    main = layout[0].objects[-1]
    assert main.objects[1] is ex.exercise.panel()
    question = ex.exercise.question.object
    assert f"{v.values['phi']:g}" in question and "s07" in question
    assert "°" in ex.exercise.answer.label and "0.2" in ex.exercise.answer.label  # unit, tolerance
    # the link in the address bar keeps the exercise
    assert ex.exercise.link_suffix() == "&exercise=mean-i-revised&student=s07"
    assert not any(m.visible and m.object for m in ex.controls.messages.values())


def test_the_links_own_settings_win_over_the_variants(off):
    v = rpam.get_exercise("mean-i-revised").variant("s07")
    phi = v.values["phi"] + 3
    ex = Explorer(link("mean-i-revised", "s07", phi=phi))
    assert ex.state.phi == phi  # a reloaded page keeps what the student set
    assert ex.state.h == v.values["h"]


def test_wrong_then_right_with_one_more_hint_per_attempt(off):
    ex = Explorer(link("calibrate-h", "s01"))
    view = ex.exercise
    v = view.variant
    assert len(v.hints) >= 2
    first = text_of(view.submit(f"{v.answer + 0.5:.4f}"))
    assert "Not yet" in first and "too high" in first
    assert v.hints[0][:30] in first.replace("&#x27;", "'") and v.hints[1][:30] not in first
    second = text_of(view.submit(f"{v.answer - 0.3:.4f}"))
    assert "too low" in second and v.hints[1][:30] in second
    off_by = view.feedback.error
    assert off_by == pytest.approx(-0.3, abs=1e-4)
    assert f"{v.answer:.4g}" not in second  # rpam's value is not shown
    right = text_of(view.submit(f"{v.answer:.5f}"))
    assert right.strip().startswith("✓ Right") and "<li>" not in view.result.object
    assert view.attempts == 3


def test_rpams_value_only_when_the_teacher_says_so(off):
    config = answers_db.Settings(show_answer=True)
    v = rpam.get_exercise("lock-phi").variant("s02")
    view = ExerciseView(v, config=config)
    shown = text_of(view.submit("1"))
    assert f"rpam's value: {v.answer:.4g} deg" in shown
    hidden = ExerciseView(v, config=answers_db.Settings())
    assert "rpam's value" not in hidden.submit("1")


def test_a_choice_exercise_has_a_choice_box_and_the_record(off):
    ex = Explorer(link("which-model", "s03"))
    view = ex.exercise
    v = view.variant
    assert list(view.answer.options) == ["", *v.choices]
    assert view.download is not None and view.download.filename == "which-model-s03.csv"
    assert view._record().read() == v.record_csv()
    wrong = next(c for c in v.choices if c != v.answer)
    assert "Not yet" in view.submit(wrong)
    assert "Right" in view.submit(v.answer)
    assert "Type an answer first" in view.submit("")


@pytest.mark.parametrize("answer, says", [
    ("9" * 5000, "too long"),
    (b"\x00\x01\xff", "not text"),
    ("12\x00", "control character"),
    ("1\u202e2", "control character"),
    (None, "not text"),
    (["1"], "not text"),
])
def test_hostile_answers_are_refused_without_an_attempt(off, answer, says):
    view = ExerciseView(rpam.get_exercise("lock-phi").variant("s04"))
    shown = view.submit(answer)
    assert says in shown and view.attempts == 0 and view.feedback is None


@pytest.mark.parametrize("answer", ["nan", "NaN", "inf", "1; DROP TABLE answers; --", "' OR '1'='1",
                                    "1e999", "<script>alert(1)</script>"])
def test_odd_answers_are_read_as_text_and_wrong(off, answer):
    view = ExerciseView(rpam.get_exercise("lock-phi").variant("s04"))
    shown = view.submit(answer)
    assert view.attempts == 1 and view.feedback.right is False and view.feedback.value is None
    assert "<script>" not in shown  # escaped in the page


def test_a_session_is_rate_limited(off):
    clock = [0.0]
    config = answers_db.Settings(per_minute=3)
    view = ExerciseView(rpam.get_exercise("lock-phi").variant("s05"), config=config)
    view._limit = answers_db.RateLimit(3, clock=lambda: clock[0])
    for _ in range(3):
        assert "Not yet" in view.submit("1")
    assert "Too many answers: at most 3 a minute" in view.submit("1")
    assert view.attempts == 3
    clock[0] = 59.0
    assert "Too many" in view.submit("1")
    clock[0] = 60.5
    assert "Not yet" in view.submit("1") and view.attempts == 4


@pytest.mark.parametrize("args, says", [
    (link("nope", "s01"), "exercise = 'nope' from the link is not an exercise: one of lock-phi"),
    (link("lock-phi", "a b"), "student = 'a b' is not allowed: 1 to 64 characters"),
    ({"student": [b"s01"]}, "no exercise: add exercise=NAME, one of lock-phi"),
    ({"exercise": [b"lock-phi"]}, "but no student: add student=ID"),
    (link("lock-phi", "x" * 500), "student = 'xxxx"),
])
def test_a_bad_link_is_one_line_and_the_explorer_opens_as_usual(off, args, says):
    ex = Explorer(dict(args, phi=[b"33"]))
    pane = ex.exercise.panel()
    assert says in pane.object.replace("&#x27;", "'")
    assert "\n" not in pane.object and len(pane.object) < 400
    assert ex.exercise.link_suffix() == "" and ex.state.phi == 33.0
    assert not any(m.visible and "unknown link" in (m.object or "") for m in ex.controls.messages.values())
    assert ex.view is not None  # the plots as usual
    ex.__panel__()


def test_no_exercise_in_the_link_no_view():
    view, args = from_link({"phi": [b"30"]})
    assert view is None and args == {"phi": [b"30"]}
    assert from_link(None) == (None, {})


def test_answers_are_recorded_when_the_teacher_turns_it_on(off, tmp_path, monkeypatch):
    monkeypatch.setenv("RPAM_ANSWERS", "1")
    monkeypatch.setenv("RPAM_ANSWERS_DB", str(tmp_path / "class.sqlite3"))
    answers_db.start()
    ex = Explorer(link("exceed-time", "s09"))
    v = ex.exercise.variant
    ex.exercise.submit("1")
    ex.exercise.submit("x" * 1000)  # refused: not stored
    ex.exercise.submit(f"{v.answer:.4f}")
    _, store = answers_db.current()
    rows = store.answers()
    assert [(r.student_id, r.exercise, r.seed, r.answer, r.right) for r in rows] == [
        ("s09", "exceed-time", str(v.seed), "1", False), ("s09", "exceed-time", str(v.seed), f"{v.answer:.4f}", True)]
    assert rows[0].at.endswith("Z") and rows[0].at <= rows[1].at


def test_enter_in_the_box_checks_the_answer(off):
    view = ExerciseView(rpam.get_exercise("lock-phi").variant("s06"), config=answers_db.Settings())
    view.answer.value = "3"
    view.answer.param.trigger("enter_pressed")
    assert view.attempts == 1 and "Not yet" in view.result.object


class _SlowStore:
    """A store whose writes wait until the test lets them go (``release``), or fail."""

    def __init__(self, fail=False):
        import threading

        self.go, self.started, self.rows, self.fail = threading.Event(), threading.Event(), [], fail

    def record(self, *row, at=None):
        self.started.set()
        assert self.go.wait(30), "the test never released the write"
        if self.fail:
            raise OSError("connection refused (the database is down)")
        self.rows.append(row)
        return at

    def record_later(self, *row):
        return answers_db._writer().submit(self.record, *row)


def test_a_served_answer_is_stored_in_the_writer_thread_not_on_the_loop(off):
    """The feedback comes back while the database still holds the write: a slow or
    unreachable database never holds the server's loop (every session's changes run there)."""
    v = rpam.get_exercise("lock-phi").variant("s11")
    store = _SlowStore()
    view = ExerciseView(v, config=answers_db.Settings(enabled=True), store=store, background=True)
    shown = view.submit(f"{v.answer:.4f}")
    assert "Right" in shown and not store.rows  # answered; the write not done yet
    assert store.started.wait(30)
    store.go.set()
    answers_db._writer().submit(lambda: None).result(30)  # the queue behind it drained
    assert store.rows == [("s11", "lock-phi", v.seed, f"{v.answer:.4f}", True)]
    assert view.result.object == shown  # nothing to add


def test_an_answer_the_database_refuses_is_said_in_its_feedback(off, caplog):
    from rpam_explorer.views.exercise import UNRECORDED

    v = rpam.get_exercise("lock-phi").variant("s12")
    store = _SlowStore(fail=True)
    view = ExerciseView(v, config=answers_db.Settings(enabled=True), store=store, background=True)
    shown = view.submit("1")
    assert UNRECORDED not in shown
    store.go.set()
    answers_db._writer().submit(lambda: None).result(30)
    assert view.result.object.startswith(shown) and UNRECORDED in view.result.object
    assert "was not recorded: OSError" in caplog.text
    # a later answer's feedback is not touched by an earlier write that failed
    store2 = _SlowStore(fail=True)
    view2 = ExerciseView(v, config=answers_db.Settings(enabled=True), store=store2, background=True)
    view2.submit("1")
    later = view2.submit(f"{v.answer:.4f}")
    store2.go.set()
    answers_db._writer().submit(lambda: None).result(30)
    assert view2.result.object.startswith(later) and view2.result.object.count("rpam-exercise-unrecorded") == 1


def test_the_writer_runs_in_order_and_never_keeps_a_process_alive():
    w = answers_db._writer()
    assert w._thread.daemon and w._thread.is_alive()
    got = []
    futures = [w.submit(got.append, k) for k in range(50)]
    boom = w.submit(lambda: 1 / 0)
    w.drain(30)
    assert got == list(range(50)) and all(f.done() for f in futures)
    assert isinstance(boom.exception(), ZeroDivisionError)
    assert w.submit(lambda: "still running").result(30) == "still running"  # after a failure too


def test_a_teachers_file_is_served_beside_rpams_exercises(off, tmp_path, monkeypatch):
    """serving/catalogue.py: with RPAM_EXERCISES_FILE, a sheet's link to the teacher's own
    exercise opens its variant, as rpam.load_exercises reads the file; rpam's stay."""
    from rpam_explorer.serving import catalogue

    path = tmp_path / "mine.toml"
    path.write_text(OWN, "utf-8")
    monkeypatch.setenv(catalogue.FILE, str(path))
    assert list(catalogue.exercises()) == [*rpam.EXERCISES, "my-lock"]
    expected = rpam.load_exercises(path)["my-lock"].variant("s03")
    view, settings = from_link(link("my-lock", "s03"))
    assert view.error is None and view.variant.values == expected.values
    assert view.variant.answer == pytest.approx(expected.answer)
    assert settings == dict(expected.settings)
    assert "my-lock" in text_of(from_link(link("no-such", "s03"))[0].error)  # the names it lists
    # without the file, the same link is one line naming the exercises there are
    monkeypatch.delenv(catalogue.FILE)
    view, _ = from_link(link("my-lock", "s03"))
    assert view.variant is None and "'my-lock'" in view.error and "my-lock," not in view.error


@pytest.mark.parametrize("content, says", [
    (None, "cannot be read"),
    ("[my-lock]\ntitle = 1\n", "my-lock"),
    (OWN.replace("[my-lock]", "[lock-phi]"), "give yours another name"),
])
def test_a_bad_file_of_exercises_stops_the_start_with_one_line(tmp_path, monkeypatch, capsys, content, says):
    from rpam_explorer import serving
    from rpam_explorer.serving import catalogue

    path = tmp_path / "mine.toml"
    if content is not None:
        path.write_text(content, "utf-8")
    monkeypatch.setenv(catalogue.FILE, str(path))
    with pytest.raises(catalogue.CatalogueConfigError):
        catalogue.settings()
    with pytest.raises(SystemExit) as exc:
        serving.main()
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"RPAM_EXERCISES_FILE = {str(path)!r}" in err and says in err, err
    assert err.count(str(path)) == 1, err  # the path once


def test_the_teachers_page_reads_the_answers_to_their_own_exercises(tmp_path, monkeypatch):
    """serving/teacher.py's summary checks an answer to the teacher's own exercise against
    its variant (the same file served); without the file it counts the answer as unread."""
    from types import SimpleNamespace

    from rpam_explorer.serving import catalogue, teacher

    path = tmp_path / "mine.toml"
    path.write_text(OWN, "utf-8")
    v = rpam.load_exercises(path)["my-lock"].variant("s03")
    rows = [SimpleNamespace(exercise="my-lock", student_id="s03", answer=f"{v.answer + 1.0:.3f}", right=False,
                            at="2026-12-24T16:00:00"),
            SimpleNamespace(exercise="my-lock", student_id="s03", answer=f"{v.answer:.3f}", right=True,
                            at="2026-12-24T16:01:00")]
    monkeypatch.setenv(catalogue.FILE, str(path))
    (ex,) = teacher.summary(rows)
    assert (ex["title"], ex["unit"], ex["tolerance"], ex["unread"]) == (v.title, "deg", 0.25, 0)
    assert ex["students"]["s03"]["first_right"] == 2
    monkeypatch.delenv(catalogue.FILE)
    assert teacher.summary(rows)[0]["unread"] == 2
