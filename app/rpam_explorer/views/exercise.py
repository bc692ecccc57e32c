"""A student's exercise in the explorer (issue 35 item 2): the link ``?exercise=NAME&student=ID``
opens the student's variant (rpam: ``rpam.get_exercise(NAME).variant(ID)``, of rpam's
exercises and the teacher's file, serving/catalogue.py): the question
above the plots, the explorer set up as the variant's settings say (its link parameters,
read by query.read like any link's), an answer box with the unit (a choice of names for a
choice exercise), the record's download for an exercise with one, and the feedback of
``Variant.check``: right or wrong with how far off, one more hint per wrong attempt, and
rpam's value only when the teacher's settings say so (RPAM_EXERCISE_SHOW_ANSWER=1).

Each answer is checked before anything is done with it (serving/answers.py: text of at most
100 characters, no control character; a session submits at most RPAM_ANSWERS_PER_MINUTE in
a minute) and, when the teacher records the class's answers, stored there. One view per
session (its Explorer's); nothing here is shared between sessions. Every number shown comes
from rpam; one column, narrow-friendly (the phone layout keeps it whole).
"""

from __future__ import annotations

import html
import io
import logging
from urllib.parse import urlencode

import panel as pn
from panel.io.state import set_curdoc

import rpam

from ..compat_versions import button_color, label
from ..patches.workarounds import served
from ..query import _show
from ..query import _text as _link_text
from ..serving import answers as answers_db
from ..serving import catalogue

log = logging.getLogger(__name__)
#: Said after the feedback when an answer could not be stored for the teacher.
UNRECORDED = "(Your answer could not be recorded for the teacher: tell them.)"

#: The link's keys this view reads (query.read never sees them).
LINK_KEYS = ("exercise", "student")
#: The answer box's width at most [px]: narrow-friendly, stretched below it.
MAX_WIDTH = 640


def _text(raw):
    return "" if raw is None else _link_text(raw)


def _names():
    return catalogue.names()


def from_link(args):
    """``(view, args)``: the link's exercise view (None when the link names no exercise nor
    student) and the link's other parameters, under which the variant's settings are put
    (the link's own win: a reloaded page keeps what the student set)."""
    args = dict(args or {})
    if not any(k in args for k in LINK_KEYS):
        return None, args
    name = _text(args.pop("exercise", None)).strip()
    sid = _text(args.pop("student", None)).strip()
    if not name:
        return ExerciseView(error=f"This link has student = {_show(sid)} but no exercise: add "
                                  f"exercise=NAME, one of {_names()}. The explorer opens as usual."), args
    try:
        exercise = catalogue.get(name)
    except rpam.ParameterError:
        return ExerciseView(error=f"exercise = {_show(name)} from the link is not an exercise: one of "
                                  f"{_names()}. The explorer opens as usual."), args
    if not sid:
        return ExerciseView(error=f"This link has exercise = {_show(name)} but no student: add "
                                  "student=ID (your id on the teacher's roster). The explorer opens "
                                  "as usual."), args
    try:
        rpam.check_student_id(sid, name="student")
    except rpam.ParameterError as err:
        return ExerciseView(error=f"From the link: {err}. The explorer opens as usual."), args
    try:
        variant = exercise.variant(sid)
    except Exception as err:  # never a traceback in the page; the log keeps it
        log.exception("exercise %s: the variant of %s failed", name, sid)
        return ExerciseView(error=f"Exercise {name}: your variant could not be made ({type(err).__name__}: "
                                  f"{err}). The explorer opens as usual."), args
    merged = dict(variant.settings)
    merged.update(args)
    return ExerciseView(variant), merged


class ExerciseView:
    """One session's exercise: the question, the answer box, the feedback (or, for a bad
    link, one line saying what is wrong with it)."""

    def __init__(self, variant=None, *, error=None, config=None, store=None, background=None):
        """``config``/``store``: the answers' Settings and Store (default: the process's,
        serving/answers.current). ``background``: store an answer in the process's writer
        thread (answers.Store.record_later) and not on the caller's; default: in a served
        session (the server's event loop runs every session's changes)."""
        self.variant, self.error = variant, error
        self._background = background
        self.attempts = 0
        self.feedback = None  # the last rpam Feedback
        self._config, self._store = config, store
        self._limit = None
        self._panel = None
        if variant is not None:
            self._build()

    # --- the link ----------------------------------------------------------------------------
    def link_suffix(self):
        """What the address bar keeps after the explorer's settings: ``&exercise=…&student=…``
        (nothing for a bad link)."""
        if self.variant is None:
            return ""
        return "&" + urlencode({"exercise": self.variant.exercise, "student": self.variant.student_id})

    def _answers(self):
        if self._config is None:
            try:
                self._config, self._store = answers_db.current()
            except answers_db.AnswersConfigError as err:
                log.error("answers off: %s", err)
                self._config, self._store = answers_db.Settings(), None
        if self._limit is None:
            self._limit = answers_db.RateLimit(self._config.per_minute)
        return self._config, self._store

    # --- the view ------------------------------------------------------------------------------
    def _build(self):
        v = self.variant
        e = html.escape
        self.question = pn.pane.HTML(
            f'<h2 style="font-size:1.2em;margin:0 0 .3em">Exercise: {e(v.title)}</h2>'
            f'<p style="margin:0 0 .3em">Student <b>{e(v.student_id)}</b></p>'
            f'<p class="rpam-exercise-question" style="line-height:1.45;margin:0">{e(v.question)}</p>',
            sizing_mode="stretch_width", margin=(0, 10), css_classes=["rpam-exercise-text"])
        unit = {"-": "no unit", "deg": "°"}.get(v.unit, v.unit)
        if v.kind == "choice":
            self.answer = pn.widgets.Select(**label("Your answer"), options=["", *v.choices], value="",
                                            sizing_mode="stretch_width", max_width=MAX_WIDTH,
                                            css_classes=["rpam-exercise-answer"])
        else:
            text = f"Your answer ({unit}, within {v.tolerance:g})"
            self.answer = pn.widgets.TextInput(**label(text), placeholder="a number, e.g. 12.5",
                                               max_length=answers_db.MAX_ANSWER_CHARS,
                                               sizing_mode="stretch_width", max_width=MAX_WIDTH,
                                               css_classes=["rpam-exercise-answer"])
            self.answer.param.watch(lambda e: self.submit(self.answer.value), "enter_pressed")
        self.check_button = pn.widgets.Button(**label("Check my answer"), **button_color("primary"), width=160,
                                              css_classes=["rpam-exercise-check"])
        self.check_button.on_click(lambda e: self.submit(self.answer.value))
        self.result = pn.pane.HTML("", sizing_mode="stretch_width", margin=(0, 10),
                                   css_classes=["rpam-exercise-feedback"])
        objects = [self.question, self.answer, self.check_button]
        self.download = None
        if v.has_record:
            self.download = pn.widgets.FileDownload(
                callback=self._record, filename=f"{v.exercise}-{v.student_id}.csv",
                label="Download your record (CSV)", width=260,
                css_classes=["rpam-exercise-record"])
            objects.insert(1, self.download)
        objects.append(self.result)
        self._panel = pn.Column(*objects, sizing_mode="stretch_width", css_classes=["rpam-exercise"],
                                styles={"border-left": "4px solid #2a6f97", "padding-left": "6px"})

    def _record(self):
        return io.StringIO(self.variant.record_csv())

    def panel(self):
        if self._panel is None:  # a bad link: its one line
            self._panel = pn.pane.Alert(html.escape(self.error or ""), alert_type="warning",
                                        sizing_mode="stretch_width", margin=(0, 10),
                                        css_classes=["rpam-exercise-error"])
        return self._panel

    # --- an answer ---------------------------------------------------------------------------------
    def submit(self, answer):
        """Check ``answer`` (what the box holds) and show the feedback; store it when the
        class's answers are recorded. Returns the message shown (never raises)."""
        if self.variant is None:
            return self.error
        try:
            return self._submit(answer)
        except Exception as err:  # never a traceback in the page
            log.exception("exercise %s: an answer failed", self.variant.exercise)
            return self._show(f"Your answer could not be checked ({type(err).__name__}).", "bad")

    def _submit(self, answer):
        v = self.variant
        config, store = self._answers()
        text, why = answers_db.clean_answer(answer)
        if why is not None:
            return self._show(html.escape(why), "bad")
        if not self._limit.allow():
            return self._show(f"Too many answers: at most {config.per_minute} a minute. Try again in "
                              f"{max(1, round(self._limit.wait))} s.", "bad")
        self.attempts += 1
        fb = v.check(text, attempt=self.attempts)
        self.feedback = fb
        note, future = "", None
        if store is not None:
            if self._in_background():
                future = store.record_later(v.student_id, v.exercise, v.seed, text, fb.right)
            else:
                try:
                    store.record(v.student_id, v.exercise, v.seed, text, fb.right)
                except Exception as err:
                    self._not_recorded(err)
                    note = " " + UNRECORDED
        parts = [html.escape(fb.message + note)]
        if config.show_answer and not fb.right:
            shown = fb.expected if isinstance(fb.expected, str) else f"{fb.expected:.4g}"
            parts.append("rpam's value: " + html.escape(str(shown))
                         + ("" if v.unit in ("", "-") else f" {html.escape(v.unit)}"))
        hints = "" if fb.right else "".join(f"<li>{html.escape(h)}</li>" for h in fb.hints)
        shown = self._show(" ".join(parts), "ok" if fb.right else "bad",
                           hints=f'<ul class="rpam-exercise-hints">{hints}</ul>' if hints else "")
        if future is not None:
            self._when_written(future, shown)
        return shown

    def _in_background(self):
        return served() if self._background is None else self._background

    def _not_recorded(self, err):
        v = self.variant
        log.error("exercise %s: the answer of %s was not recorded: %s: %s", v.exercise,
                  v.student_id, type(err).__name__, err)

    def _when_written(self, future, shown):
        """When the writer thread has stored the answer whose feedback is ``shown``: if that
        failed, the feedback says so (set on the session's own loop), unless a later answer's
        feedback has replaced it."""
        doc = pn.state.curdoc if served() else None

        def tell():
            if self.result.object == shown:
                self.result.object = shown + f'<p class="rpam-exercise-unrecorded">{html.escape(UNRECORDED)}</p>'

        def done(f):
            err = f.exception()
            if err is None:
                return
            self._not_recorded(err)
            if doc is not None:
                def in_doc():
                    with set_curdoc(doc):
                        tell()

                doc.add_next_tick_callback(in_doc)  # thread-safe: runs on the session's loop
            else:
                tell()

        future.add_done_callback(done)

    def _show(self, message_html, kind, hints=""):
        color = "#1b7a3a" if kind == "ok" else "#a4262c"
        mark = "✓" if kind == "ok" else "✗"
        self.result.object = (f'<p class="rpam-exercise-{kind}" role="status" style="color:{color};'
                              f'font-weight:600;margin:.3em 0">{mark} {message_html}</p>{hints}')
        return self.result.object
