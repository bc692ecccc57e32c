"""The class's answers (issue 35 item 4): each answer a student submits in the explorer's
exercise view (views/exercise.py), stored in a database when the teacher turns it on, and
read back by the teacher's page (teacher.py). Off by default.

What is stored, one row per submitted answer, and nothing else: the student's id, the
exercise's name, the variant's seed (rpam.student_seed, as text: it is 64 bits unsigned),
the answer as the student typed it (text), whether rpam found it right, and the time (UTC,
ISO 8601). SQLite in a file by default, PostgreSQL (psycopg 3, the ``postgres`` extra) when
RPAM_DATABASE_URL names one: several servers behind a proxy then share one database.

Environment (read at start by :func:`settings`; a bad value stops the server with one line):
  RPAM_ANSWERS              1: record the answers (default 0: nothing is stored)
  RPAM_DATABASE_URL         postgresql://USER:PASSWORD@HOST:PORT/DB (or postgres://), or
                            sqlite:///PATH; setting it turns recording on
  RPAM_ANSWERS_DB           the SQLite file when RPAM_DATABASE_URL is unset
                            (default rpam-answers.sqlite3 in the server's working directory)
  RPAM_ANSWERS_PER_MINUTE   answers a session may submit in any 60 s (default 10, 1..1000)
  RPAM_TEACHER_TOKEN        the teacher page's token (16 to 200 printable ASCII characters,
                            no space); unset: no teacher page (404). Needs recording on.
  RPAM_EXERCISE_SHOW_ANSWER 1: the feedback shows rpam's value after a wrong answer
                            (default 0: only how far off)

The schema is made when the server starts and migrated by version (the schema_version table;
:data:`MIGRATIONS`), under a lock (SQLite's BEGIN IMMEDIATE, PostgreSQL's advisory lock), so
servers starting together migrate once. An answer reaches SQL only as a bound parameter.

The one thing shared by the sessions of a process is the :class:`Store` and its pool of
connections (thread-safe: a connection is used by one caller at a time). A served session
stores an answer through :meth:`Store.record_later`, in the process's one writer thread, so
that a slow or unreachable database (PostgreSQL's connect timeout is 10 s) never holds the
server's event loop, where every session's changes run; answers are written in the order
they came.
"""

from __future__ import annotations

import atexit
import concurrent.futures
import contextlib
import datetime as _dt
import os
import queue
import re
import threading
import time
import unicodedata
from collections import deque
from dataclasses import dataclass
from urllib.parse import urlsplit

#: The schema's version this code writes (:data:`MIGRATIONS` brings a database to it).
SCHEMA_VERSION = 2
#: The SQLite file's default name (in the server's working directory).
DEFAULT_SQLITE = "rpam-answers.sqlite3"
#: The most characters and UTF-8 bytes of a stored answer (rpam reads at most 100 characters).
MAX_ANSWER_CHARS = 100
MAX_ANSWER_BYTES = 400
#: Answers a session may submit in any RATE_WINDOW_S seconds (RPAM_ANSWERS_PER_MINUTE).
DEFAULT_PER_MINUTE = 10
RATE_WINDOW_S = 60.0
#: Connections kept open per process.
POOL_SIZE = 4
#: The columns of a stored answer, in order (the CSV's header too).
COLUMNS = ("id", "student_id", "exercise", "seed", "answer", "right", "at")

#: version -> the statements that bring the schema from version - 1 to it ("{id}" is the
#: dialect's auto-numbered key). 1: the answers table; 2: an index by exercise (the teacher
#: page reads one exercise at a time).
MIGRATIONS = {
    1: ("CREATE TABLE answers (id {id}, student_id TEXT NOT NULL, exercise TEXT NOT NULL, "
        "seed TEXT NOT NULL, answer TEXT NOT NULL, is_right INTEGER NOT NULL, at TEXT NOT NULL)",),
    2: ("CREATE INDEX answers_by_exercise ON answers (exercise, id)",),
}
_ID = {"sqlite": "INTEGER PRIMARY KEY AUTOINCREMENT", "postgresql": "BIGSERIAL PRIMARY KEY"}
#: PostgreSQL's advisory lock key of the migration (any fixed 64-bit number).
_PG_LOCK = 0x72_70_61_6D_61_6E_73  # "rpamans"


class AnswersConfigError(ValueError):
    """A bad answers setting, or a database that cannot be used: one line naming it."""


@dataclass(frozen=True)
class Settings:
    """The answers' settings of this server (:func:`settings`)."""

    enabled: bool = False
    dialect: str = "sqlite"  # "sqlite" or "postgresql"
    target: str = DEFAULT_SQLITE  # the SQLite path or the PostgreSQL URL
    per_minute: int = DEFAULT_PER_MINUTE
    token: str | None = None
    show_answer: bool = False

    def where(self):
        """The database as a log line may name it (a URL's password left out)."""
        if self.dialect == "sqlite":
            return f"SQLite file {os.path.abspath(self.target)}"
        p = urlsplit(self.target)
        return f"PostgreSQL database {p.path.lstrip('/') or '(default)'} on {p.hostname or 'localhost'}"


def _flag(environ, name):
    raw = (environ.get(name) or "").strip()
    if raw in ("", "0"):
        return False
    if raw == "1":
        return True
    raise AnswersConfigError(f"{name} = {raw!r} is not allowed: 0 or 1 (default 0)")


def settings(environ=None):
    """The answers' :class:`Settings` from the environment (see the module's docstring).
    Raises AnswersConfigError (one line naming the variable, its value and what is allowed)."""
    env = os.environ if environ is None else environ
    enabled = _flag(env, "RPAM_ANSWERS")
    show = _flag(env, "RPAM_EXERCISE_SHOW_ANSWER")
    url = (env.get("RPAM_DATABASE_URL") or "").strip()
    dialect, target = "sqlite", (env.get("RPAM_ANSWERS_DB") or "").strip() or DEFAULT_SQLITE
    if url:
        enabled = True
        scheme = url.split(":", 1)[0].lower()
        if scheme in ("postgresql", "postgres"):
            dialect, target = "postgresql", url
        elif scheme == "sqlite" and url.lower().startswith("sqlite:///") and len(url) > 10:
            dialect, target = "sqlite", url[10:]
        else:
            shown = re.sub(r"//[^@/]*@", "//…@", url)[:80]
            raise AnswersConfigError(f"RPAM_DATABASE_URL = {shown!r} is not allowed: "
                                     "postgresql://USER:PASSWORD@HOST:PORT/DB or sqlite:///PATH")
    raw = (env.get("RPAM_ANSWERS_PER_MINUTE") or "").strip()
    per_minute = DEFAULT_PER_MINUTE
    if raw:
        try:
            per_minute = int(raw)
        except ValueError:
            per_minute = 0
        if not 1 <= per_minute <= 1000:
            raise AnswersConfigError(f"RPAM_ANSWERS_PER_MINUTE = {raw!r} is not allowed: an integer "
                                     f"1..1000 (default {DEFAULT_PER_MINUTE})")
    token = env.get("RPAM_TEACHER_TOKEN")
    if token is not None and token != "":
        if not re.fullmatch(r"[!-~]{16,200}", token):
            raise AnswersConfigError("RPAM_TEACHER_TOKEN (not shown) is not allowed: 16 to 200 "
                                     "printable ASCII characters without space")
        if not enabled:
            raise AnswersConfigError("RPAM_TEACHER_TOKEN is set but no answer is recorded: set "
                                     "RPAM_ANSWERS=1 (or RPAM_DATABASE_URL)")
    else:
        token = None
    return Settings(enabled, dialect, target, per_minute, token, show)


# --- an answer, checked before it is stored ---------------------------------------------------------
def clean_answer(answer):
    """``(text, None)`` for an answer that may be stored (str, stripped, 1 to
    MAX_ANSWER_CHARS characters and MAX_ANSWER_BYTES bytes of UTF-8, no control character),
    else ``(None, message)``: one line saying what is wrong, for the student."""
    if isinstance(answer, bytes):
        return None, "The answer is not text: type a number or a name."
    if not isinstance(answer, str):
        return None, "The answer is not text: type a number or a name."
    if len(answer) > 4 * MAX_ANSWER_CHARS:
        return None, f"The answer is too long ({len(answer)} characters): at most {MAX_ANSWER_CHARS}."
    text = answer.strip()
    if not text:
        return None, "Type an answer first."
    if len(text) > MAX_ANSWER_CHARS:
        return None, f"The answer is too long ({len(text)} characters): at most {MAX_ANSWER_CHARS}."
    for ch in text:
        cat = unicodedata.category(ch)
        if cat in ("Cc", "Cs", "Co", "Cn") or (cat == "Cf" and ch not in "\u200d"):
            return None, (f"The answer holds a control character (U+{ord(ch):04X}): type only "
                          "letters, digits and signs.")
    if len(text.encode("utf-8")) > MAX_ANSWER_BYTES:
        return None, f"The answer is too long: at most {MAX_ANSWER_BYTES} bytes."
    return text, None


class RateLimit:
    """At most ``n`` events in any ``window`` seconds (one session's answers): ``allow()`` is
    True and counts one, or False with :attr:`wait` the seconds until the next is allowed."""

    def __init__(self, n, window=RATE_WINDOW_S, clock=time.monotonic):
        self.n, self.window, self.clock = int(n), float(window), clock
        self._times = deque()
        self.wait = 0.0

    def allow(self):
        now = self.clock()
        while self._times and now - self._times[0] >= self.window:
            self._times.popleft()
        if len(self._times) >= self.n:
            self.wait = self.window - (now - self._times[0])
            return False
        self._times.append(now)
        self.wait = 0.0
        return True


# --- the database ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Answer:
    """One stored answer."""

    id: int
    student_id: str
    exercise: str
    seed: str
    answer: str
    right: bool
    at: str


def _now():
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="microseconds").replace("+00:00", "Z")


class _Pool:
    """Connections of one process, each used by one caller at a time; after a fork (several
    server processes) the parent's are dropped, never used."""

    def __init__(self, connect, size=POOL_SIZE):
        self._connect, self._size = connect, size
        self._idle = queue.LifoQueue()
        self._pid = os.getpid()
        self._lock = threading.Lock()

    @contextlib.contextmanager
    def connection(self):
        with self._lock:
            if os.getpid() != self._pid:  # forked: the parent's sockets are not ours
                self._idle = queue.LifoQueue()
                self._pid = os.getpid()
        try:
            conn = self._idle.get_nowait()
        except queue.Empty:
            conn = self._connect()
        try:
            yield conn
        except BaseException:
            with contextlib.suppress(Exception):
                conn.close()
            raise
        if self._idle.qsize() < self._size:
            self._idle.put(conn)
        else:
            conn.close()

    def close(self):
        while True:
            try:
                conn = self._idle.get_nowait()
            except queue.Empty:
                return
            with contextlib.suppress(Exception):
                conn.close()


class Store:
    """The answers' database: :meth:`record` one answer, :meth:`answers` read them back.
    Made by :meth:`open`, which creates or migrates the schema."""

    def __init__(self, settings):
        self.settings = settings
        self.dialect = settings.dialect
        self._pool = _Pool(self._connect)

    # connections and statements
    def _connect(self):
        if self.dialect == "sqlite":
            import sqlite3

            conn = sqlite3.connect(self.settings.target, timeout=30, isolation_level=None,
                                   check_same_thread=False)
            conn.execute("PRAGMA busy_timeout = 30000")
            conn.execute("PRAGMA journal_mode = WAL")  # readers do not block the writers
            conn.execute("PRAGMA synchronous = NORMAL")
            return conn
        try:
            import psycopg
        except ImportError:
            raise AnswersConfigError("RPAM_DATABASE_URL names a PostgreSQL database but psycopg is "
                                     "not installed: pip install 'rpam[app,postgres]'") from None
        return psycopg.connect(self.settings.target, autocommit=True, connect_timeout=10)

    def _sql(self, text):
        """A statement with ``?`` placeholders in the dialect's style (psycopg: ``%s``)."""
        return text if self.dialect == "sqlite" else text.replace("?", "%s")

    @contextlib.contextmanager
    def _transaction(self, conn, immediate=False):
        if self.dialect == "sqlite":
            conn.execute("BEGIN IMMEDIATE" if immediate else "BEGIN")
            try:
                yield conn
            except BaseException:
                conn.execute("ROLLBACK")
                raise
            conn.execute("COMMIT")
        else:
            with conn.transaction():
                yield conn

    @classmethod
    def open(cls, settings):
        """The store of ``settings``, its schema made or migrated to SCHEMA_VERSION. Raises
        AnswersConfigError (one line) when the database cannot be reached or is newer."""
        store = cls(settings)
        try:
            store.migrate()
        except AnswersConfigError:
            raise
        except Exception as exc:
            msg = " ".join(str(exc).split())[:300]
            raise AnswersConfigError(f"the answers' database ({settings.where()}) cannot be used: "
                                     f"{type(exc).__name__}: {msg}") from None
        return store

    def version(self):
        """The schema's version in the database (0: none yet)."""
        with self._pool.connection() as conn:
            return self._version(conn)

    def _version(self, conn):
        cur = conn.cursor()
        if self.dialect == "sqlite":
            cur.execute("SELECT name FROM sqlite_master WHERE type = 'table' AND name = 'schema_version'")
        else:
            cur.execute("SELECT tablename FROM pg_tables WHERE schemaname = current_schema() "
                        "AND tablename = 'schema_version'")
        if cur.fetchone() is None:
            return 0
        cur.execute("SELECT MAX(version) FROM schema_version")
        row = cur.fetchone()
        return int(row[0]) if row and row[0] is not None else 0

    def migrate(self):
        """Bring the schema to SCHEMA_VERSION (each step of MIGRATIONS in one transaction,
        with the schema_version row); returns the versions applied."""
        applied = []
        with self._pool.connection() as conn, self._transaction(conn, immediate=True):
            cur = conn.cursor()
            if self.dialect == "postgresql":
                cur.execute("SELECT pg_advisory_xact_lock(%s)", (_PG_LOCK,))
            have = self._version(conn)
            if have > SCHEMA_VERSION:
                raise AnswersConfigError(
                    f"the answers' database ({self.settings.where()}) has schema version {have}, "
                    f"newer than this rpam's {SCHEMA_VERSION}: upgrade rpam or use another database")
            if have == 0:
                cur.execute("CREATE TABLE schema_version (version INTEGER NOT NULL)")
            for v in range(have + 1, SCHEMA_VERSION + 1):
                for stmt in MIGRATIONS[v]:
                    cur.execute(stmt.format(id=_ID[self.dialect]))
                cur.execute("DELETE FROM schema_version")
                cur.execute(self._sql("INSERT INTO schema_version (version) VALUES (?)"), (v,))
                applied.append(v)
        return applied

    def record(self, student_id, exercise, seed, answer, right, at=None):
        """Store one answer (every value a bound parameter), answered at ``at`` (ISO 8601
        UTC; default now); returns its row's time."""
        at = at or _now()
        with self._pool.connection() as conn:
            conn.cursor().execute(
                self._sql("INSERT INTO answers (student_id, exercise, seed, answer, is_right, at) "
                          "VALUES (?, ?, ?, ?, ?, ?)"),
                (str(student_id), str(exercise), str(seed), str(answer), 1 if right else 0, at))
        return at

    def record_later(self, student_id, exercise, seed, answer, right):
        """:meth:`record` in the process's writer thread (:func:`_writer`), with the time of
        now: a Future of its row's time (or of its exception)."""
        return _writer().submit(self.record, student_id, exercise, seed, answer, right, _now())

    def answers(self, exercise=None):
        """The stored answers (of one exercise, or all), in the order they came."""
        sql = "SELECT id, student_id, exercise, seed, answer, is_right, at FROM answers"
        params = ()
        if exercise is not None:
            sql += " WHERE exercise = ?"
            params = (str(exercise),)
        with self._pool.connection() as conn:
            cur = conn.cursor()
            cur.execute(self._sql(sql + " ORDER BY id"), params)
            rows = cur.fetchall()
        return [Answer(int(r[0]), r[1], r[2], r[3], r[4], bool(r[5]), r[6]) for r in rows]

    def close(self):
        self._pool.close()


# --- the process's writer ----------------------------------------------------------------------------
#: How long the process, as it exits, waits for the answers still to be written [s].
EXIT_WAIT_S = 5.0


class _Writer:
    """One daemon thread running the calls given to :meth:`submit`, in order, each a Future.
    Daemon, so that a database that does not answer cannot keep a stopping server alive (a
    pool's worker threads are joined at exit, each queued write then waiting out its connect
    timeout); as the process exits it waits up to :data:`EXIT_WAIT_S` for the queue."""

    def __init__(self):
        self._queue = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._run, name="rpam-answers", daemon=True)
        self._thread.start()

    def submit(self, fn, *args):
        future = concurrent.futures.Future()
        self._queue.put((future, fn, args))
        return future

    def _run(self):
        while True:
            future, fn, args = self._queue.get()
            if not future.set_running_or_notify_cancel():
                continue
            try:
                future.set_result(fn(*args))
            except BaseException as err:  # handed to whoever waits on the future
                future.set_exception(err)

    def drain(self, timeout=EXIT_WAIT_S):
        """Wait until what was submitted before this call has run (at most ``timeout`` s)."""
        try:
            self.submit(lambda: None).result(timeout)
        except concurrent.futures.TimeoutError:
            pass


_WRITER = {}  # pid -> the _Writer of that process (a forked child has none of its parent's threads)


def _writer():
    """The process's one writer thread (made when first needed, again in a forked child)."""
    pid = os.getpid()
    with _LOCK:
        w = _WRITER.get(pid)
        if w is None:
            _WRITER.clear()
            w = _WRITER[pid] = _Writer()
            atexit.register(w.drain)
        return w


# --- the process's store -----------------------------------------------------------------------------
_LOCK = threading.Lock()
_CURRENT = {}  # "settings" -> Settings, "store" -> Store or None: the process's, made once


def start(environ=None):
    """At the server's start: read :func:`settings`, and when recording is on make or migrate
    the schema (raises AnswersConfigError, one line). Returns the Settings."""
    s = settings(environ)
    with _LOCK:
        old = _CURRENT.get("store")
        if old is not None:
            old.close()
        _CURRENT["settings"] = s
        _CURRENT["store"] = store = Store.open(s) if s.enabled else None
    if store is not None:
        store.close()  # no connection crosses a fork (RPAM_NUM_PROCS); each process makes its own
    return s


def current():
    """(Settings, Store or None) of this process: those of :func:`start`, or (a ``panel
    serve`` started by hand) of the environment at the first call."""
    with _LOCK:
        if "settings" not in _CURRENT:
            s = settings()
            _CURRENT["settings"] = s
            _CURRENT["store"] = Store.open(s) if s.enabled else None
        return _CURRENT["settings"], _CURRENT["store"]


def reset():
    """Forget the process's store (tests)."""
    with _LOCK:
        store = _CURRENT.pop("store", None)
        _CURRENT.pop("settings", None)
    if store is not None:
        store.close()
