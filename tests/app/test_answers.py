"""The class's answers (issue 35 item 4): the settings, the schema made and migrated by
version, answers stored as bound text, the pool under threads, the teacher page's token and
what it shows, and 40 concurrent protocol sessions of a served explorer whose answers arrive
once each, none lost; with SQLite in a file and with a real PostgreSQL server.

PostgreSQL: RPAM_TEST_POSTGRES_URL (default postgresql://rpam:rpam@127.0.0.1:5432/rpam_test,
the role and database tests/run.sh makes); each test works in a schema of its own. Where no
server can be reached, its cases skip with one line.
"""

from __future__ import annotations

import asyncio
import importlib.util
import os
import re
import sqlite3
import threading
import time
import urllib.parse
import uuid
from pathlib import Path

import pytest

pytest.importorskip("panel")

import rpam  # noqa: E402
from rpam_explorer.serving import answers as answers_db  # noqa: E402
from rpam_explorer.serving import teacher  # noqa: E402

from .._threads import run_in_thread  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
PG_URL = os.environ.get("RPAM_TEST_POSTGRES_URL", "postgresql://rpam:rpam@127.0.0.1:5432/rpam_test")
TOKEN = "a-teachers-token-0123456789"


def _load(name, path):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _pg_admin():
    """A connection to the test database, or pytest.skip with one line."""
    try:
        import psycopg
    except ImportError:
        pytest.skip("psycopg is not installed (pip install 'rpam[postgres]')")
    try:
        return psycopg.connect(PG_URL, autocommit=True, connect_timeout=3)
    except Exception as exc:
        pytest.skip(f"no PostgreSQL server at {PG_URL.split('@')[-1]} ({type(exc).__name__}): "
                    "tests/run.sh installs and starts one")


@pytest.fixture(params=["sqlite", "postgresql"])
def backend(request, tmp_path):
    """(Settings, the URL a server is given) of an empty database of each kind."""
    if request.param == "sqlite":
        path = tmp_path / "answers.sqlite3"
        yield answers_db.Settings(True, "sqlite", str(path)), f"sqlite:///{path}"
        return
    admin = _pg_admin()
    schema = "t_" + uuid.uuid4().hex[:12]
    admin.execute(f"CREATE SCHEMA {schema}")
    sep = "&" if "?" in PG_URL else "?"
    url = PG_URL + sep + "options=" + urllib.parse.quote(f"-csearch_path={schema}")
    try:
        yield answers_db.Settings(True, "postgresql", url), url
    finally:
        admin.execute(f"DROP SCHEMA {schema} CASCADE")
        admin.close()


@pytest.fixture
def store(backend):
    s = answers_db.Store.open(backend[0])
    yield s
    s.close()


# --- the settings ------------------------------------------------------------------------------------
def test_off_by_default_and_each_setting_read():
    s = answers_db.settings({})
    assert not s.enabled and s.token is None and not s.show_answer and s.per_minute == 10
    s = answers_db.settings({"RPAM_ANSWERS": "1", "RPAM_ANSWERS_DB": "/x/class.db", "RPAM_TEACHER_TOKEN": TOKEN,
                             "RPAM_ANSWERS_PER_MINUTE": "5", "RPAM_EXERCISE_SHOW_ANSWER": "1"})
    assert (s.enabled, s.dialect, s.target, s.token, s.per_minute, s.show_answer) == (
        True, "sqlite", "/x/class.db", TOKEN, 5, True)
    s = answers_db.settings({"RPAM_DATABASE_URL": "postgresql://u:secret@db.example:5433/class"})
    assert s.enabled and s.dialect == "postgresql" and "secret" not in s.where()
    assert answers_db.settings({"RPAM_DATABASE_URL": "sqlite:///tmp/a.db"}).target == "tmp/a.db"


@pytest.mark.parametrize("env, says", [
    ({"RPAM_ANSWERS": "yes"}, "RPAM_ANSWERS = 'yes' is not allowed: 0 or 1"),
    ({"RPAM_DATABASE_URL": "mysql://u:pw@h/db"}, "RPAM_DATABASE_URL = 'mysql://…@h/db' is not allowed"),
    ({"RPAM_ANSWERS": "1", "RPAM_ANSWERS_PER_MINUTE": "0"}, "RPAM_ANSWERS_PER_MINUTE = '0' is not allowed"),
    ({"RPAM_ANSWERS": "1", "RPAM_TEACHER_TOKEN": "short"}, "RPAM_TEACHER_TOKEN (not shown) is not allowed: 16"),
    ({"RPAM_TEACHER_TOKEN": TOKEN}, "RPAM_TEACHER_TOKEN is set but no answer is recorded"),
])
def test_a_bad_setting_is_one_line_naming_it(env, says):
    with pytest.raises(answers_db.AnswersConfigError) as err:
        answers_db.settings(env)
    assert says in str(err.value) and "\n" not in str(err.value)
    assert "pw" not in str(err.value)


def test_the_served_command_stops_on_a_bad_setting_with_one_line(monkeypatch, capsys):
    from rpam_explorer import serving

    monkeypatch.setenv("RPAM_TEACHER_TOKEN", TOKEN)
    monkeypatch.delenv("RPAM_ANSWERS", raising=False)
    monkeypatch.delenv("RPAM_DATABASE_URL", raising=False)
    with pytest.raises(SystemExit) as exit_:
        serving.main(port=1)
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "RPAM_TEACHER_TOKEN is set but no answer is recorded" in err


def test_an_unreachable_database_is_one_line():
    s = answers_db.Settings(True, "sqlite", "/nonexistent-dir/x/answers.sqlite3")
    with pytest.raises(answers_db.AnswersConfigError) as err:
        answers_db.Store.open(s)
    assert "cannot be used" in str(err.value) and "\n" not in str(err.value)


# --- the schema --------------------------------------------------------------------------------------
def test_the_schema_is_made_at_its_version(store):
    assert store.version() == answers_db.SCHEMA_VERSION == 2
    assert store.migrate() == []  # a second start changes nothing
    assert store.answers() == []


def _v1(settings):
    """A database as version 1 of the schema left it, with one answer."""
    st = answers_db.Store(settings)
    with st._pool.connection() as conn:
        cur = conn.cursor()
        cur.execute("CREATE TABLE schema_version (version INTEGER NOT NULL)")
        cur.execute(answers_db.MIGRATIONS[1][0].format(id=answers_db._ID[settings.dialect]))
        cur.execute(st._sql("INSERT INTO schema_version (version) VALUES (?)"), (1,))
    st.record("s01", "lock-phi", "12", "38.8", True)  # an answer's row is the same in version 1
    st.close()


def _indexes(store):
    with store._pool.connection() as conn:
        cur = conn.cursor()
        if store.dialect == "sqlite":
            cur.execute("SELECT name FROM sqlite_master WHERE type = 'index' AND tbl_name = 'answers'")
        else:
            cur.execute("SELECT indexname FROM pg_indexes WHERE schemaname = current_schema() "
                        "AND tablename = 'answers'")
        return {r[0] for r in cur.fetchall()}


def test_a_version_1_database_is_migrated_and_keeps_its_answers(backend):
    settings = backend[0]
    _v1(settings)
    st = answers_db.Store(settings)
    assert st.version() == 1 and "answers_by_exercise" not in _indexes(st)
    assert st.migrate() == [2]
    assert st.version() == 2 and "answers_by_exercise" in _indexes(st)
    rows = st.answers()
    assert [(r.student_id, r.exercise, r.seed, r.answer, r.right) for r in rows] == [
        ("s01", "lock-phi", "12", "38.8", True)]
    st.close()


def test_a_newer_schema_is_refused_with_one_line(store):
    with store._pool.connection() as conn:
        conn.cursor().execute(store._sql("UPDATE schema_version SET version = ?"), (99,))
    with pytest.raises(answers_db.AnswersConfigError) as err:
        answers_db.Store.open(store.settings)
    assert "schema version 99, newer than this rpam's 2" in str(err.value)


# --- answers ------------------------------------------------------------------------------------------
HOSTILE = ["1'); DROP TABLE answers; --", "' OR '1'='1", "nan", "NaN", "-inf", "1e999", "Robert\"; --",
           "%s %s %(x)s ?", "\\x00", "ünïcødé 角度 😀", "<script>alert(1)</script>", "=HYPERLINK(\"x\")"]


def test_hostile_answers_are_stored_as_text_without_effect(store):
    v = rpam.get_exercise("lock-phi").variant("s01")
    for k, text in enumerate(HOSTILE):
        clean, why = answers_db.clean_answer(text)
        assert why is None and clean == text
        store.record(f"s{k:02d}", "lock-phi", v.seed, clean, v.check(clean).right)
    rows = store.answers()
    assert [r.answer for r in rows] == HOSTILE and not any(r.right for r in rows)
    assert store.version() == 2 and len(store.answers("lock-phi")) == len(HOSTILE)
    assert store.answers("lock-phi' OR '1'='1") == []
    csv_text = teacher.answers_csv(rows)
    assert "'=HYPERLINK" in csv_text and ",-inf," in csv_text  # no formula; a number kept


@pytest.mark.parametrize("answer, says", [
    ("9" * 101, "too long (101 characters): at most 100"),
    ("9" * 10_000_000, "too long"),
    (b"12", "not text"),
    (bytes(range(256)), "not text"),
    ("1\x00", "control character (U+0000)"),
    ("1\x1b[2J", "control character (U+001B)"),
    ("\ud800", "control character (U+D800)"),
    ("é" * 90 + "😀" * 10, None),
    ("   ", "Type an answer first"),
    (float("nan"), "not text"),
])
def test_answers_are_checked_before_storing(answer, says):
    text, why = answers_db.clean_answer(answer)
    if says is None:
        assert why is None and text == answer
    else:
        assert text is None and says in why and "\n" not in why


def test_the_rate_limit_counts_a_sliding_minute():
    t = [0.0]
    lim = answers_db.RateLimit(2, clock=lambda: t[0])
    assert lim.allow() and lim.allow() and not lim.allow()
    assert lim.wait == pytest.approx(60.0)
    t[0] = 30
    assert not lim.allow() and lim.wait == pytest.approx(30.0)
    t[0] = 60.01
    assert lim.allow() and lim.allow() and not lim.allow()


def test_the_pool_serves_many_threads_at_once(store):
    errors = []

    def work(k):
        try:
            for j in range(10):
                store.record(f"t{k:02d}", "lock-phi", "1", f"{k}.{j}", False)
        except Exception as exc:  # pragma: no cover - what the test looks for
            errors.append(exc)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(40)]
    for th in threads:
        th.start()
    for th in threads:
        th.join(60)
    assert not errors
    got = sorted(r.answer for r in store.answers())
    assert got == sorted(f"{k}.{j}" for k in range(40) for j in range(10))


# --- the teacher page ---------------------------------------------------------------------------------
def _fill(store, n_students=60, per_student=5):
    """Answers of n_students to lock-phi, calibrate-h and which-model (per_student each, the
    last right), as students give them."""
    n = 0
    for k in range(n_students):
        sid = f"s{k:03d}"
        name = ("lock-phi", "calibrate-h", "which-model")[k % 3]
        v = rpam.get_exercise(name).variant(sid)
        for j in range(per_student):
            last = j == per_student - 1
            if v.kind == "choice":
                text = v.answer if last else next(c for c in v.choices if c != v.answer)
            else:
                text = f"{v.answer + (0 if last else (j + 1) * 2 * v.tolerance):.6g}"
            store.record(sid, name, v.seed, text, v.check(text).right)
            n += 1
    return n


def _fetch(app_patterns, path, headers=None):
    """(status, body) of a GET of ``path`` on a tornado Application of ``app_patterns``."""
    from tornado.httpclient import AsyncHTTPClient, HTTPClientError
    from tornado.testing import bind_unused_port
    from tornado.web import Application

    async def run():
        sock, port = bind_unused_port()
        from tornado.httpserver import HTTPServer

        server = HTTPServer(Application(app_patterns))
        server.add_sockets([sock])
        try:
            resp = await AsyncHTTPClient().fetch(f"http://127.0.0.1:{port}{path}", headers=headers,
                                                 raise_error=False, request_timeout=120)
            return resp.code, resp.body.decode(), dict(resp.headers)
        finally:
            server.stop()

    return run_in_thread(run, 180)


@pytest.fixture
def served_store(store, monkeypatch):
    monkeypatch.setitem(answers_db._CURRENT, "settings", store.settings)
    monkeypatch.setitem(answers_db._CURRENT, "store", store)
    return store


def test_no_token_no_page():
    assert teacher.patterns(answers_db.Settings(True)) == []
    code, _, _ = _fetch(teacher.patterns(answers_db.Settings(True)) or [(r"/other", teacher.TeacherPage,
                                                                         {"token": TOKEN})], "/teacher")
    assert code == 404


@pytest.mark.parametrize("path, headers", [
    ("/teacher", None), ("/teacher?token=", None), ("/teacher?token=wrong", None),
    (f"/teacher?token={TOKEN[:-1]}", None), (f"/teacher?token={TOKEN}x", None),
    ("/teacher/answers.csv", None), ("/teacher/answers.csv?token=nope", None),
    ("/teacher", {"Authorization": "Bearer wrong"}),
])
def test_the_teacher_page_refuses_a_missing_or_wrong_token(served_store, path, headers):
    served_store.record("s01", "lock-phi", "1", "38.8", True)
    settings = answers_db.Settings(True, token=TOKEN)
    code, body, head = _fetch(teacher.patterns(settings), path, headers)
    assert code == 403 and "s01" not in body and "38.8" not in body
    assert body.count("\n") == 1 and "token" in body


def test_the_teacher_page_shows_each_exercise_and_times_300_answers(served_store, capsys):
    n = _fill(served_store)
    assert n == 300
    rows = served_store.answers()
    settings = answers_db.Settings(True, token=TOKEN)
    from rpam._teaching.exercises import _variant  # the variants kept by rpam, forgotten: a cold page

    _variant.cache_clear()
    t0 = time.perf_counter()
    code, page, head = _fetch(teacher.patterns(settings), f"/teacher?token={TOKEN}")
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    code2, _, _ = _fetch(teacher.patterns(settings), "/teacher", {"Authorization": f"Bearer {TOKEN}"})
    again = time.perf_counter() - t0
    assert code == code2 == 200 and head["Cache-Control"] == "no-store"
    with capsys.disabled():
        print(f"\nteacher page with {n} answers ({served_store.dialect}): {first * 1e3:.0f} ms (first, its "
              f"60 variants made again by rpam), {again * 1e3:.0f} ms (again)")
    sections = re.findall(r'<section data-exercise="([^"]+)">(.*?)</section>', page, re.S)
    assert [s[0] for s in sections] == ["lock-phi", "calibrate-h", "which-model"]
    for name, body in sections:
        counts = re.search(r"<b>(\d+)</b> students answered, <b>(\d+)</b> of them right; (\d+) answers, "
                           r"(\d+) right", body).groups()
        assert tuple(map(int, counts)) == (20, 20, 100, 20)
        assert len(re.findall(r'<tr data-student="', body)) == 20
        bars = [int(c) for c in re.findall(r'class="bar" data-count="(\d+)"', body)]
        assert sum(bars) == 100  # every answer in the spread
        assert "yes (answer 5)" in body
    # the CSV: every answer, as stored
    code, text, head = _fetch(teacher.patterns(settings), f"/teacher/answers.csv?token={TOKEN}")
    assert code == 200 and head["Content-Type"].startswith("text/csv")
    lines = text.strip().split("\n")
    assert lines[0] == ",".join(answers_db.COLUMNS) and len(lines) == 301
    assert lines[1].split(",")[1:6] == [rows[0].student_id, rows[0].exercise, rows[0].seed,
                                        rows[0].answer, str(int(rows[0].right))]


def test_the_histogram_is_of_the_answers_distance_from_rpams_value():
    svg = teacher.histogram_svg([-0.05, 0.0, 0.02, 0.3, 5.0, -7.0], 0.1, "deg")
    bars = [int(c) for c in re.findall(r'data-count="(\d+)"', svg)]
    assert sum(bars) == 6 and svg.startswith("<svg") and "0 (rpam)" in svg
    assert teacher.histogram_svg([], 0.1, "deg") == "<p>No number to draw.</p>"


# --- 40 concurrent protocol sessions ----------------------------------------------------------------
wsclient = _load("rpam_wsclient", ROOT / "benchmarks" / "wsclient.py")
served = _load("rpam_answers_served", ROOT / "tests" / "browser" / "served.py")


def _model(doc, css):
    for d in wsclient._walk(doc):
        if d.get("type") == "object" and css in (d.get("attributes", {}).get("css_classes") or []):
            return d["id"]
    raise AssertionError(f"no model with class {css} in the document")


async def _student(base, sid, answers_to_give, timeout=120):
    """One student's protocol session: open the link, type each answer and press Check; the
    feedback texts received."""
    loop = asyncio.get_running_loop()
    import urllib.request

    link = base + "?" + urllib.parse.urlencode({"exercise": "lock-phi", "student": sid})
    html = await loop.run_in_executor(None, lambda: urllib.request.urlopen(link, timeout=timeout).read().decode())
    sess = wsclient.Session(base, timeout=timeout)
    doc = await sess.connect(html)
    box, button = _model(doc, "rpam-exercise-answer"), _model(doc, "rpam-exercise-check")
    got = []
    try:
        for text in answers_to_give:
            await sess._send("PATCH-DOC", {"events": [
                {"kind": "ModelChanged", "model": {"id": box}, "attr": "value", "new": text}]})
            click = {"kind": "MessageSent", "msg_type": "bokeh_event", "msg_data": {
                "type": "event", "name": "button_click",
                "values": {"type": "map", "entries": [["model", {"id": button}]]}}}
            await sess._send("PATCH-DOC", {"events": [click]})
            deadline = time.monotonic() + timeout
            while time.monotonic() < deadline:
                header, content = await sess._read()
                m = re.search(r"rpam-exercise-(ok|bad)[^>]*?&gt;[^ ]+ ([^&]*)", content)
                if header["msgtype"] == "PATCH-DOC" and m:
                    got.append(m.group(2))
                    break
    finally:
        await sess.close()
    return got


def test_answers_from_40_concurrent_sessions_arrive_once_each(backend, capsys):
    settings, url = backend
    answers_db.Store.open(settings).close()
    s = served.start_server(env={"RPAM_DATABASE_URL": url, "RPAM_ANSWERS_PER_MINUTE": "100",
                                 "RPAM_TEACHER_TOKEN": TOKEN})
    ids = [f"c{k:02d}" for k in range(40)]
    want = {}
    for sid in ids:
        v = rpam.get_exercise("lock-phi").variant(sid)
        want[sid] = [f"{v.answer + 1:.4f}", f"{v.answer:.4f}"]

    async def all_of_them():
        return await asyncio.gather(*(_student(s.url, sid, want[sid]) for sid in ids), return_exceptions=True)

    try:
        t0 = time.perf_counter()
        results = run_in_thread(all_of_them, 600)
        took = time.perf_counter() - t0
        failed = [r for r in results if isinstance(r, BaseException)]
        assert not failed, f"{len(failed)} sessions failed: {failed[:3]!r}"
        for sid, got in zip(ids, results):
            assert len(got) == 2 and got[0].startswith("Not yet: 1 deg too high") and got[1].startswith("Right"), (sid, got)
        st = answers_db.Store(settings)
        deadline = time.monotonic() + 60  # the server writes in its writer thread, after the feedback
        while len(rows := st.answers()) < 80 and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(0.5)
        rows = st.answers()  # and no more come: once each
        st.close()
        stored = sorted((r.student_id, r.answer, r.right) for r in rows)
        assert stored == sorted((sid, a, k == 1) for sid in ids for k, a in enumerate(want[sid]))
        assert len(rows) == 80 and len({r.id for r in rows}) == 80  # once each, none lost
        with capsys.disabled():
            print(f"\n40 concurrent sessions ({settings.dialect}): {len(rows)} of 80 answers stored once "
                  f"each in {took:.1f} s")
        import urllib.request

        with urllib.request.urlopen(s.url + f"teacher?token={TOKEN}", timeout=60) as r:
            page = r.read().decode()
        assert "<b>40</b> students answered, <b>40</b> of them right; 80 answers, 40 right" in page
        assert "Traceback" not in s.log() and "ERROR" not in s.log()
    finally:
        served.stop_server(s)


def test_no_token_at_start_no_teacher_page_served(tmp_path):
    import urllib.error
    import urllib.request

    s = served.start_server(env={"RPAM_ANSWERS": "1", "RPAM_ANSWERS_DB": str(tmp_path / "a.sqlite3")})
    try:
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(s.url + f"teacher?token={TOKEN}", timeout=30)
        assert err.value.code == 404
        assert sqlite3.connect(tmp_path / "a.sqlite3").execute("SELECT MAX(version) FROM schema_version"
                                                                ).fetchone() == (2,)  # made at start
    finally:
        served.stop_server(s)
