"""The one way the explorer is served: the ``panel serve`` argv and :func:`main`, used by
``rpam explore`` (the installed command, rpam/_cli_explore.py; the Dockerfile runs it), by
the README's command in a checkout (``python -m app.serve`` from the repository root, or
``python app/serve.py``) and by the tests; and :func:`session`, what the served script
(serving/app.py, in the wheel too) runs for each browser session.
docs/deployment.md says how to deploy it.

Environment (all optional; a bad value stops ``main`` with one line and exit status 2):
  RPAM_PORT            port, 1..65535 (default 5006)
  RPAM_ADDRESS         address to bind (default 127.0.0.1; the Docker image sets 0.0.0.0)
  RPAM_ALLOW_ORIGIN    allowed websocket origin(s), comma-separated host[:port]
                       (default localhost:PORT and 127.0.0.1:PORT)
  RPAM_ALLOW_ANY_ORIGIN  1 to accept an origin whose host is ``*`` (default 0: refused)
  RPAM_NUM_PROCS       server processes, an integer >= 1 (default 1)
  PYTHONMALLOC         Python's allocator; unset, ``python -m app.serve`` sets it to
                       ``malloc`` on glibc Linux (see :func:`exec_with_allocator`)
  RPAM_PATCHES         auto | off | on (default auto): the patches of Panel and Bokeh used
                       where checked on the installed versions, none, or all (patches/)
  RPAM_PATCHES_SKIP    patches left out, comma-separated names (patches.PATCHES)
  BOKEH_VALIDATE_DOC   unset, set to ``false``: Bokeh does not re-check each new session's
                       document (the tests check it once)
  RPAM_EXERCISES_FILE  a TOML file of the teacher's own exercises, served beside rpam's
                       (catalogue.py; ``rpam explore --exercises``)
  RPAM_ANSWERS, RPAM_DATABASE_URL, RPAM_ANSWERS_DB, RPAM_ANSWERS_PER_MINUTE,
  RPAM_TEACHER_TOKEN, RPAM_EXERCISE_SHOW_ANSWER
                       the exercises' answers and the teacher page (answers.py, teacher.py)

Why a ``*`` origin is refused: the origin check is what stops any other web page that a
student has open from opening a websocket to this server (the server has no login) and
driving sessions on it; ``*`` turns the check off. Name the host[:port] the browsers type.
BOKEH_ALLOW_WS_ORIGIN, if set, would replace this list inside Bokeh unchecked: it is refused.
"""

from __future__ import annotations

import os
import sys
import weakref
from pathlib import Path

#: The served script (it calls :func:`session`): inside the package, so that the installed
#: wheel serves it from any working directory. app/app.py, for ``panel serve app/app.py`` in
#: a checkout, runs the same function.
APP = Path(__file__).resolve().with_name("app.py")
#: The page's title.
TITLE = "rpam explorer"
#: Liveness endpoint (``--liveness``): answers 200 while the server is up.
LIVENESS = "liveness"
#: Why ``--reuse-sessions``: without it the GET of the page builds the session (runs the app)
#: and the page's websocket must then reach the process that built it. With several
#: processes (RPAM_NUM_PROCS) they share one listening socket, so the websocket often reached
#: the other process, which built the session a second time: 0.75-1.0 s of server time per
#: session with 2 processes against 0.42-0.53 s with one (benchmarks/opening.py). With it,
#: Panel renders each page from one kept session of the process (the session of its first
#: page, kept for the life of the process: ~6 MB); a page holds no document, only its roots'
#: places and the token of a new session, whose payload carries the request's query
#: arguments. The session is built once, where its websocket connects, from those
#: arguments, and a page fetched by something that runs no script builds nothing.
REUSE_SESSIONS = True
#: Sessions: every 5 s, drop those with no open websocket for 15 s (a closed tab).
CHECK_UNUSED_MS = 5000
UNUSED_LIFETIME_MS = 15000
#: permessage-deflate on the websocket (``--websocket-compression-level``, zlib's level):
#: 1, the fastest, since each slider change's arrays are deflated on the server as they go.
WEBSOCKET_COMPRESSION_LEVEL = 1
#: tornado Application settings the server is made with, through the ``customize_kwargs``
#: hook of Panel's (and Bokeh's) serve command, which their docstring offers to subclasses
#: (Bokeh's Server passes keywords it does not know on to tornado's Application):
#: ``compress_response`` gzips every response of a type worth it (HTML, JS, CSS, JSON:
#: tornado's GZipContentEncoding) for a browser that accepts it. Measured with
#: benchmarks/page_weight.py. ``panel serve`` run by hand (without :func:`main`) has none.
TORNADO_SETTINGS = {"compress_response": True}


class ConfigError(ValueError):
    """A bad serve setting; the message is one line naming it, its value and what is allowed."""


def _env_int(name, default, low, high=None):
    raw = os.environ.get(name)
    if raw is None or raw.strip() == "":
        return default
    allowed = f"an integer {low}..{high}" if high is not None else f"an integer >= {low}"
    try:
        value = int(raw.strip())
    except ValueError:
        value = None
    if value is None or value < low or (high is not None and value > high):
        raise ConfigError(f"{name} = {raw!r} is not allowed: {allowed} (default {default})")
    return value


def _any_host(origin):
    """True for an origin that matches every host (Bokeh: ``*``, ``*:*``, ``*:PORT``)."""
    return origin.rsplit(":", 1)[0] == "*"


def argv(port=None, address=None, allow_origin=None, extra=()):
    """The ``panel serve`` command line (a list), with every option the explorer needs.

    Raises ConfigError for a bad RPAM_PORT, RPAM_NUM_PROCS or RPAM_ALLOW_ANY_ORIGIN, for an
    origin whose host is ``*`` (from the argument or RPAM_ALLOW_ORIGIN) unless
    RPAM_ALLOW_ANY_ORIGIN=1, and when BOKEH_ALLOW_WS_ORIGIN is set.
    """
    port = int(port) if port is not None else _env_int("RPAM_PORT", 5006, 1, 65535)
    num_procs = _env_int("RPAM_NUM_PROCS", 1, 1)
    any_origin = _env_int("RPAM_ALLOW_ANY_ORIGIN", 0, 0, 1)
    if os.environ.get("BOKEH_ALLOW_WS_ORIGIN"):
        raise ConfigError(
            f"BOKEH_ALLOW_WS_ORIGIN = {os.environ['BOKEH_ALLOW_WS_ORIGIN']!r} is not allowed: it would "
            "replace the checked origins; unset it and use RPAM_ALLOW_ORIGIN"
        )
    address = address or os.environ.get("RPAM_ADDRESS", "127.0.0.1")
    origins = allow_origin or os.environ.get("RPAM_ALLOW_ORIGIN") or f"localhost:{port},127.0.0.1:{port}"
    if isinstance(origins, str):
        origins = [o.strip() for o in origins.split(",") if o.strip()]
    for o in origins:
        if _any_host(o) and not any_origin:
            raise ConfigError(
                f"RPAM_ALLOW_ORIGIN = {o!r} is not allowed: a '*' host lets any web page open a "
                "websocket to this server; name the host[:port] the browsers use "
                "(or set RPAM_ALLOW_ANY_ORIGIN=1 to accept any)"
            )
    cmd = ["panel", "serve", str(APP), "--address", address, "--port", str(port)]
    for o in origins:
        cmd += ["--allow-websocket-origin", o]
    cmd += [
        "--liveness", "--liveness-endpoint", LIVENESS,
        # the page at "/" (not only /app), and no CDN: every script and style from this server
        "--index", "app",
        "--num-procs", str(num_procs),
        "--check-unused-sessions", str(CHECK_UNUSED_MS),
        "--unused-session-lifetime", str(UNUSED_LIFETIME_MS),
        "--websocket-compression-level", str(WEBSOCKET_COMPRESSION_LEVEL),
    ] + (["--reuse-sessions"] if REUSE_SESSIONS else [])
    return cmd + list(extra)


#: Python's allocator for the served process on glibc Linux (PYTHONMALLOC).
ALLOCATOR = "malloc"


def _glibc():
    """True when this process runs on glibc (not musl, not macOS or Windows)."""
    try:
        return (os.confstr("CS_GNU_LIBC_VERSION") or "").startswith("glibc")
    except (AttributeError, KeyError, OSError, ValueError):
        return False


def exec_with_allocator(environ=None, execve=os.execve):
    """Run this command again, in this process (same pid), with ``PYTHONMALLOC=malloc``:
    only on glibc Linux, only when PYTHONMALLOC is unset (a value the user set is kept, e.g.
    ``PYTHONMALLOC=pymalloc`` for Python's default), and only from the program entry
    (app/serve.py, ``rpam explore``), never from ``main`` (which tests call in their own
    process).
    Returns False when it does not exec (also when the exec itself fails: the server then
    starts with the allocator it has).

    Why: Python's own small-object allocator (pymalloc) keeps each 1 MiB arena until the
    last object in it is freed. Each session allocates about 80 000 blocks across those
    arenas, and a few objects that outlive it (library caches, timers) keep the arena
    resident, so after sessions close RSS stays near the peak of concurrent sessions, and
    reads 20-30 MB higher or lower from one reading to the next (counted inside a server
    under benchmarks/soak.py: 159-186 arenas held for 75 MB of live objects, the same
    objects at every reading).
    With glibc's malloc, the gc policy's ``malloc_trim`` after a collection returns every
    free page (gcpolicy.py), so the RSS follows what is alive."""
    environ = os.environ if environ is None else environ
    if environ.get("PYTHONMALLOC") or not sys.platform.startswith("linux"):
        return False
    if not _glibc() or not sys.executable:
        return False
    try:
        execve(sys.executable, [sys.executable, *sys.orig_argv[1:]], dict(environ, PYTHONMALLOC=ALLOCATOR))
    except OSError:
        return False
    return True


def process_hooks():
    """This process's patches of Bokeh and Panel (patches/__init__.py: each registered, used
    only on the versions it was checked on, RPAM_PATCHES=auto|off|on), installed once per
    process: by :func:`main`, by ``panel serve --setup`` (serving/setup.py), or else by the
    first session (later calls return at once). Returns the decision (patches.decide)."""
    from .. import patches

    return patches.install()


def _session_setup():
    """What a session needs before its Explorer: the process's patches (installed once), the
    line that says which are in use (once per process), the loop's handler of closed sockets
    and the stylesheets pinned to this server (each where its patch is in use), the page's
    icon (static.py), and Panel's settings."""
    import panel as pn

    from .. import patches
    from ..patches.closed import quiet_closed_connections
    from ..patches.offline import pin_local_resources
    from .static import link_icon

    process_hooks()  # once per process; later calls return at once
    patches.report()  # one line per process, in the server's log (set up by now)
    if patches.active("closed"):
        quiet_closed_connections()  # on this loop (idempotent)
    pin_local_resources()  # stylesheets from this server even when sessions open at once
    link_icon(pn.state.curdoc)  # the explorer's icon, kept by the browser, where it is routed
    # not "filedropper": FilePond is brought into a page when an upload is first shown
    # (views/lazy_assets.py), not sent with every page; and not Panel's signatures of every
    # Panel class for IDEs' completion, remade on each call (4.5 of its 5.4 ms a session)
    pn.extension(notifications=False, design="native", apply_signatures=False)
    pn.config.throttled = False


#: Explorers built in steps while their session was created, for the script to pick up.
_BUILT = weakref.WeakKeyDictionary()  # document -> Explorer


def session_in_steps(session_context):
    """What :func:`session` does, a part at a time (a generator; turns.py runs it while the
    session is created, the changes of the sessions already open in between), each part
    with Bokeh's property validation off (unvalidated.py)."""
    from ..patches.unvalidated import steps_unvalidated

    return steps_unvalidated(_session_parts(session_context))


def _session_parts(session_context):
    from ..explorer import Explorer

    doc = session_context._document
    _session_setup()
    explorer = yield from Explorer.in_steps()
    yield
    yield from explorer.served_in_steps(doc, TITLE)
    _BUILT[doc] = explorer


def session():
    """What the served script runs for each browser session: :func:`_session_setup` and one
    :class:`~rpam_explorer.Explorer` made servable. Bokeh runs the script once per session,
    so each session gets its own Explorer; nothing mutable lives at module level.

    The first session of a process is built here, at once; it registers
    :func:`session_in_steps` for the later sessions of its application (turns.py), which
    are built so before the script runs, and the script then returns their Explorer."""
    import panel as pn

    from ..explorer import Explorer
    from .turns import build_in_steps

    doc = pn.state.curdoc
    built = _BUILT.pop(doc, None) if doc is not None else None
    if built is not None:
        return built
    _session_setup()
    explorer = Explorer().servable(title=TITLE)
    app = _application_of(doc)
    if app is not None:
        build_in_steps(app, session_in_steps)
    return explorer


def _application_of(doc):
    """The Bokeh Application serving ``doc`` (None outside a server)."""
    ctx = getattr(doc, "session_context", None)
    server = getattr(ctx, "server_context", None)
    app_ctx = getattr(server, "application_context", None)
    return getattr(app_ctx, "application", None)


#: Bokeh settings read again each time a model is made (simple_ids), serialised
#: (serialize_include_defaults) or given a callback (perform_error_diagnostics).
PINNED_SETTINGS = ("simple_ids", "serialize_include_defaults", "perform_error_diagnostics")


def pin_bokeh_settings():
    """Read :data:`PINNED_SETTINGS` once and set them to what they read (Bokeh's
    ``settings.<name>.set_value``). Each read goes through Bokeh's order of precedence (user
    value, config files, environment, defaults), about 7 µs, and a session makes about a
    thousand of them; in the served process none of those sources changes while it serves,
    so the value is the same. A setting the installed Bokeh does not have is left out
    (``perform_error_diagnostics`` came in Bokeh 3.9: compat_versions.bokeh_setting).
    Returns {name: value}."""
    from ..compat_versions import bokeh_setting

    pinned = {}
    for name in PINNED_SETTINGS:
        setting = bokeh_setting(name)
        if setting is None:
            continue
        pinned[name] = value = setting()
        setting.set_value(value)
    return pinned


def main(args=None, *, port=None, address=None, extra=(), prefix="python -m app.serve"):
    """Check the settings (RPAM_PATCHES included) and the installed Panel and Bokeh
    (compat.py), apply :func:`process_hooks` and the garbage-collection policy
    (gcpolicy.py: a choice for the served process, not for tests that serve app.py in their
    own process) to this process, then run ``panel serve`` in it: ``args`` (an argv), or
    :func:`argv` of ``port``, ``address`` and ``extra``. A bad setting: one line starting
    with ``prefix`` (the command's name), exit status 2; so are Panel and Bokeh outside the
    supported window (compat.SUPPORTED)."""
    from .. import compat, patches
    from . import answers, catalogue

    try:
        cmd = argv(port=port, address=address, extra=extra) if args is None else args
        patches.settings()
        compat.check()
        answers.settings()
        catalogue.settings()
    except (ConfigError, patches.PatchesConfigError, compat.UnsupportedVersions,
            answers.AnswersConfigError, catalogue.CatalogueConfigError) as exc:
        print(f"{prefix}: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    from .gcpolicy import enable as gc_policy

    process_hooks()
    gc_policy()
    os.environ.setdefault("BOKEH_RESOURCES", "server")  # scripts and styles from this server, no CDN
    # Bokeh checks every model of a new session's document (about 8 % of the server's time to
    # open a session, measured with py-spy under benchmarks/opening.py); the explorer's
    # document is checked once in the test suite instead (tests/app/test_document.py), with no issue
    os.environ.setdefault("BOKEH_VALIDATE_DOC", "false")
    # Bokeh checks the signature of every callback registered with on_change (inspect.signature,
    # ~400 per session, ~6 % of opening one under cProfile); Panel's callbacks are the same
    # few functions every time, and the test suite runs with the check on
    os.environ.setdefault("BOKEH_PERFORM_ERROR_DIAGNOSTICS", "false")
    pin_bokeh_settings()
    sys.stdout, sys.stderr = OutputOutlived.wrap(sys.stdout), OutputOutlived.wrap(sys.stderr)
    sys.argv = cmd
    return run_panel_serve(cmd)


class OutputOutlived:
    """The process's stdout or stderr, which writes nowhere once its reader has gone (a
    closed pipe: ``BrokenPipeError``) instead of raising. Bokeh's SIGTERM handler prints a
    line before it stops the server's loop (``bokeh.server.server.Server._sigterm``), so a
    server whose output had been piped to a reader that closed (``| head``; unbuffered, as
    the Docker image runs it) raised in the handler and went on serving. Everything else is
    the stream's."""

    def __init__(self, stream):
        self._stream = stream

    @classmethod
    def wrap(cls, stream):
        return stream if stream is None or isinstance(stream, cls) else cls(stream)

    def _gone(self):
        self._stream = open(os.devnull, "w", encoding="utf-8")  # noqa: SIM115 (the process's)

    def write(self, text):
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            self._gone()
            return len(text)

    def flush(self):
        try:
            self._stream.flush()
        except BrokenPipeError:
            self._gone()

    def __getattr__(self, name):
        return getattr(self._stream, name)


def serve_command():
    """Panel's ``serve`` command class with :data:`TORNADO_SETTINGS` added to the server's
    keywords (its ``customize_kwargs``, the hook Panel and Bokeh document for subclasses),
    and the teacher page's routes and the static files' cache headers (static.py) in its
    ``extra_patterns``."""
    from panel.command.serve import Serve

    class RpamServe(Serve):
        def customize_kwargs(self, args, server_kwargs):
            kwargs = super().customize_kwargs(args, server_kwargs)
            kwargs.update(TORNADO_SETTINGS)
            # the answers' schema made or migrated, and the teacher page's routes (Bokeh's
            # extra_patterns; none without RPAM_TEACHER_TOKEN): answers.py, teacher.py
            from . import answers, static, teacher

            kwargs["extra_patterns"] = list(kwargs.get("extra_patterns") or []) + \
                teacher.patterns(answers.start())
            # the static files' Cache-Control: a year for a versioned URL, else no-cache; the
            # page's icon, the explorer's own (static.py, favicon.py)
            kwargs["extra_patterns"] += static.patterns()
            return kwargs

    return RpamServe


def run_panel_serve(cmd):
    """Run ``cmd`` (``["panel", "serve", ...]``) as Panel's command line does (its
    ``panel.command.main``: an error is one ``ERROR:`` line and exit status 1), with
    :func:`serve_command`'s class; any other command goes to Panel's ``main`` as it is."""
    import argparse

    from panel.command import main as panel_main
    from panel.command import die
    from panel.config import config

    if list(cmd[:2]) != ["panel", "serve"]:
        sys.argv = list(cmd)
        return panel_main()
    parser = argparse.ArgumentParser(prog="panel serve")
    command = serve_command()(parser=parser)
    parsed = parser.parse_args(list(cmd[2:]))
    try:
        ret = command.invoke(parsed)
    except Exception as e:
        if config.autoreload or config.log_level in ("DEBUG", "INFO"):
            raise
        die("ERROR: " + str(e))
    if ret is False:
        sys.exit(1)
    if ret is not True and isinstance(ret, int) and ret != 0:
        sys.exit(ret)
    return ret
