"""The teacher's page (issue 35 item 4): ``/teacher`` shows, per exercise, who answered, how
many were right, the spread of the answers (a histogram drawn here, an inline SVG), and
``/teacher/answers.csv`` every stored answer. Served only when RPAM_TEACHER_TOKEN was set at
start (and the answers are recorded: answers.py); without it the routes do not exist (404).

The token is given as ``?token=...`` or an ``Authorization: Bearer ...`` header and compared
with :func:`hmac.compare_digest` (constant time); a missing or wrong one gets 403 and one
line. The page and the CSV are never cached and send no referrer (the page's links carry
the token).

The routes are added to the server by the ``customize_kwargs`` hook of Panel's serve command
(serving.serve_command), as Bokeh's documented ``extra_patterns`` (tornado handlers beside
the application's). Every number of an answer's spread comes from rpam
(``Variant.check``: the answer less rpam's value, in the exercise's unit).
"""

from __future__ import annotations

import csv
import hmac
import html
import io
import logging
from collections import Counter

import numpy as np
from tornado.ioloop import IOLoop
from tornado.web import RequestHandler

from . import answers as answers_db

log = logging.getLogger(__name__)

#: The page's path and the CSV's.
PATH = "/teacher"
CSV_PATH = "/teacher/answers.csv"
#: Bins of an exercise's histogram.
BINS = 21


def allowed(given, token):
    """Whether ``given`` is ``token`` (constant time; False for a missing one)."""
    if not token or not isinstance(given, str) or not given:
        return False
    return hmac.compare_digest(given.encode("utf-8", "replace"), token.encode("utf-8"))


# --- what the page shows ------------------------------------------------------------------------------
def _variant(exercise, student_id):
    from . import catalogue  # (rpam, imported when the page is first asked for)

    return catalogue.get(exercise).variant(student_id)


def summary(rows):
    """Per exercise (in the order first answered): its answers, students and the spread, from
    stored answers (answers.Answer). Returns a list of dicts."""
    out = {}
    for r in rows:
        ex = out.get(r.exercise)
        if ex is None:
            ex = out[r.exercise] = {"exercise": r.exercise, "answers": 0, "right": 0, "students": {},
                                    "errors": [], "unread": 0, "choices": Counter(), "kind": None,
                                    "unit": "", "tolerance": None, "title": r.exercise}
        ex["answers"] += 1
        ex["right"] += bool(r.right)
        st = ex["students"].setdefault(r.student_id, {"attempts": 0, "right": False, "last": "",
                                                      "at": "", "first_right": None})
        st["attempts"] += 1
        st["last"], st["at"] = r.answer, r.at
        if r.right and not st["right"]:
            st["right"], st["first_right"] = True, st["attempts"]
        try:
            v = _variant(r.exercise, r.student_id)
            fb = v.check(r.answer)
        except Exception:  # an exercise this rpam does not have, an id it refuses
            ex["unread"] += 1
            continue
        ex["kind"], ex["unit"], ex["tolerance"], ex["title"] = v.kind, v.unit, v.tolerance, v.title
        if v.kind == "choice":
            if fb.value is None:
                ex["unread"] += 1
            else:
                ex["choices"][(fb.value, bool(fb.right))] += 1
        elif fb.error is None:
            ex["unread"] += 1
        else:
            ex["errors"].append(float(fb.error))
    return list(out.values())


def _unit(unit):
    return {"-": "", "deg": "°", "": ""}.get(unit, " " + unit)


def histogram_svg(errors, tolerance, unit, width=460, height=150):
    """The spread of the answers: a histogram of answer − rpam's value as an inline SVG, the
    tolerance band shaded, the answers beyond the shown range piled in the end bins."""
    e = np.asarray(errors, dtype=float)
    if e.size == 0:
        return "<p>No number to draw.</p>"
    tol = float(tolerance or 0.0)
    span = max(4.0 * tol, float(np.percentile(np.abs(e), 90)) * 1.1, 1e-12)
    counts, edges = np.histogram(np.clip(e, -span, span), bins=BINS, range=(-span, span))
    left, bottom, top = 34, height - 24, 8
    plot_w = width - left - 8
    x = lambda v: left + (v + span) / (2 * span) * plot_w  # noqa: E731
    peak = max(int(counts.max()), 1)
    y = lambda c: bottom - (bottom - top) * c / peak  # noqa: E731
    parts = [f'<svg class="rpam-histogram" viewBox="0 0 {width} {height}" width="100%" '
             f'style="max-width:{width}px" role="img" aria-label="histogram of answer minus '
             f'rpam\'s value: {e.size} answers">']
    if tol > 0:
        parts.append(f'<rect x="{x(-tol):.1f}" y="{top}" width="{x(tol) - x(-tol):.1f}" '
                     f'height="{bottom - top}" fill="#d8f0dd"/>')
    for c, lo, hi in zip(counts, edges[:-1], edges[1:]):
        if c:
            parts.append(f'<rect class="bar" data-count="{int(c)}" x="{x(lo) + 0.5:.1f}" '
                         f'y="{y(c):.1f}" width="{max(x(hi) - x(lo) - 1, 1):.1f}" '
                         f'height="{bottom - y(c):.1f}" fill="#2a6f97"/>')
    u = html.escape(_unit(unit))
    parts += [f'<line x1="{left}" y1="{bottom}" x2="{left + plot_w}" y2="{bottom}" stroke="#333"/>',
              f'<line x1="{x(0):.1f}" y1="{top}" x2="{x(0):.1f}" y2="{bottom}" stroke="#1b7a3a" '
              'stroke-dasharray="3,2"/>',
              f'<text x="{left}" y="{height - 6}" font-size="11">≤ {-span:.3g}{u}</text>',
              f'<text x="{x(0):.1f}" y="{height - 6}" font-size="11" text-anchor="middle">0 (rpam)</text>',
              f'<text x="{left + plot_w}" y="{height - 6}" font-size="11" text-anchor="end">≥ '
              f'{span:.3g}{u}</text>',
              f'<text x="{left - 4}" y="{top + 10}" font-size="11" text-anchor="end">{peak}</text>',
              "</svg>"]
    return "".join(parts)


def choices_svg(choices, width=460):
    """A choice exercise's answers: one bar per name, its right and wrong answers."""
    names = sorted({n for n, _ in choices})
    if not names:
        return "<p>No name to draw.</p>"
    peak = max(choices[(n, True)] + choices[(n, False)] for n in names)
    row, label = 22, 190
    height = row * len(names) + 6
    parts = [f'<svg class="rpam-histogram" viewBox="0 0 {width} {height}" width="100%" '
             f'style="max-width:{width}px" role="img" aria-label="answers by model name">']
    for k, n in enumerate(names):
        yk = 4 + k * row
        ok, bad = choices[(n, True)], choices[(n, False)]
        w_ok = (width - label - 40) * ok / peak
        w_bad = (width - label - 40) * bad / peak
        parts += [f'<text x="{label - 6}" y="{yk + 14}" font-size="12" text-anchor="end">{html.escape(n)}</text>',
                  f'<rect class="bar" data-count="{ok}" x="{label}" y="{yk}" width="{w_ok:.1f}" '
                  f'height="{row - 6}" fill="#1b7a3a"/>',
                  f'<rect class="bar" data-count="{bad}" x="{label + w_ok:.1f}" y="{yk}" width="{w_bad:.1f}" '
                  f'height="{row - 6}" fill="#a4262c"/>',
                  f'<text x="{label + w_ok + w_bad + 4:.1f}" y="{yk + 14}" font-size="12">{ok} right, '
                  f'{bad} wrong</text>']
    parts.append("</svg>")
    return "".join(parts)


_CSS = """body{font-family:system-ui,sans-serif;margin:1.2em;color:#111;max-width:60em}
table{border-collapse:collapse;margin:.5em 0 1.5em}td,th{border:1px solid #ccc;padding:.2em .5em;text-align:left}
.right{color:#1b7a3a}.wrong{color:#a4262c}section{margin-bottom:2em}"""


def page_html(rows, token):
    """The teacher page of the stored answers ``rows``."""
    e = html.escape
    exercises = summary(rows)
    from urllib.parse import urlencode

    csv_link = f"{CSV_PATH}?{urlencode({'token': token})}"
    body = [f"<h1>The class's answers</h1><p>{len(rows)} answers to {len(exercises)} exercise(s). "
            f'<a href="{e(csv_link)}" download="rpam-answers.csv">Download every answer (CSV)</a></p>']
    for ex in exercises:
        students = ex["students"]
        n_right = sum(1 for s in students.values() if s["right"])
        tol = ex["tolerance"]
        spread = (choices_svg(ex["choices"]) if ex["kind"] == "choice"
                  else histogram_svg(ex["errors"], tol, ex["unit"]))
        what = ("the name chosen" if ex["kind"] == "choice" else
                f"answer − rpam's value{e(_unit(ex['unit']))}" + (f", tolerance ±{tol:g}" if tol else ""))
        body.append(
            f'<section data-exercise="{e(ex["exercise"])}"><h2>{e(ex["title"])} '
            f'(<code>{e(ex["exercise"])}</code>)</h2>'
            f'<p class="counts"><b>{len(students)}</b> students answered, <b>{n_right}</b> of them right; '
            f'{ex["answers"]} answers, {ex["right"]} right'
            + (f"; {ex['unread']} not read as an answer" if ex["unread"] else "") + ".</p>"
            f"<p>The spread ({what}):</p>{spread}"
            "<table><thead><tr><th>student</th><th>answers</th><th>right</th><th>last answer</th>"
            "<th>at (UTC)</th></tr></thead><tbody>"
            + "".join(
                f'<tr data-student="{e(sid)}"><td>{e(sid)}</td><td>{s["attempts"]}</td>'
                f'<td class="{"right" if s["right"] else "wrong"}">'
                + (f"yes (answer {s['first_right']})" if s["right"] else "not yet")
                + f"</td><td><code>{e(s['last'])}</code></td><td>{e(s['at'])}</td></tr>"
                for sid, s in sorted(students.items()))
            + "</tbody></table></section>")
    if not exercises:
        body.append("<p>No answer yet.</p>")
    return ("<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>rpam: the class's answers</title><style>{_CSS}</style></head>"
            f"<body>{''.join(body)}</body></html>")


def _cell(text):
    """A CSV cell a spreadsheet does not run as a formula (``=``, ``@``, or a sign that starts
    no number: a quote put before it)."""
    s = str(text)
    if s[:1] in ("=", "@", "\t", "\r") or (s[:1] in ("+", "-") and not _is_number(s)):
        return "'" + s
    return s


def _is_number(s):
    try:
        float(s)
        return True
    except ValueError:
        return False


def answers_csv(rows):
    """Every stored answer as CSV (answers.COLUMNS)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(answers_db.COLUMNS)
    for r in rows:
        w.writerow([r.id, r.student_id, r.exercise, r.seed, _cell(r.answer), int(r.right), r.at])
    return buf.getvalue()


# --- the handlers ----------------------------------------------------------------------------------
class _TeacherBase(RequestHandler):
    def initialize(self, token):
        self._token = token

    def set_default_headers(self):
        self.set_header("Cache-Control", "no-store")
        self.set_header("Referrer-Policy", "no-referrer")
        self.set_header("X-Content-Type-Options", "nosniff")
        self.set_header("Content-Security-Policy", "default-src 'none'; style-src 'unsafe-inline'")

    def _given(self):
        auth = self.request.headers.get("Authorization", "")
        if auth.startswith("Bearer "):
            return auth[7:].strip()
        return self.get_query_argument("token", "")

    async def get(self):
        if not allowed(self._given(), self._token):
            self.set_status(403)
            self.set_header("Content-Type", "text/plain; charset=utf-8")
            self.finish("403: the teacher page needs its token (?token=... as given at the server's "
                        "start, RPAM_TEACHER_TOKEN); this one is missing or wrong\n")
            return
        try:
            text = await IOLoop.current().run_in_executor(None, self._make)
        except Exception as exc:
            log.exception("the teacher page failed")
            self.set_status(500)
            self.set_header("Content-Type", "text/plain; charset=utf-8")
            self.finish(f"500: the answers could not be read ({type(exc).__name__})\n")
            return
        self._send(text)

    def _rows(self):
        _, store = answers_db.current()
        return [] if store is None else store.answers()


class TeacherPage(_TeacherBase):
    def _make(self):
        return page_html(self._rows(), self._token)

    def _send(self, text):
        self.set_header("Content-Type", "text/html; charset=utf-8")
        self.finish(text)


class TeacherCSV(_TeacherBase):
    def _make(self):
        return answers_csv(self._rows())

    def _send(self, text):
        self.set_header("Content-Type", "text/csv; charset=utf-8")
        self.set_header("Content-Disposition", 'attachment; filename="rpam-answers.csv"')
        self.finish(text)


def patterns(settings):
    """The tornado routes of the teacher page for ``settings`` (answers.Settings): none
    without a token."""
    if not settings.token:
        return []
    kw = {"token": settings.token}
    return [(PATH, TeacherPage, kw), (CSV_PATH.replace(".", r"\."), TeacherCSV, kw)]
