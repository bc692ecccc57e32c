"""How the explorer is served: the one argv (README, Dockerfile, tests) and its checked
settings, the TCP_NODELAY hook, the Dockerfile's required items (no Docker engine runs
here), and, against the real server: the page and /liveness, no file served beyond the
app's own assets, and serving with nothing writable but /tmp (as in a read-only container)."""

import http.client
import importlib.util
import json
import os
import re
import shlex
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "app"))
pytest.importorskip("panel")

from rpam_explorer import serving  # noqa: E402
from rpam_explorer.patches import turns as turns_hook  # noqa: E402
from rpam_explorer.patches.nodelay import apply_nodelay, is_applied  # noqa: E402

from .._threads import run_in_thread as _run_in_thread  # noqa: E402

SERVED_PY = ROOT / "tests" / "browser" / "served.py"
_spec = importlib.util.spec_from_file_location("rpam_browser_served", SERVED_PY)
served = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(served)

SETTINGS = ("RPAM_PORT", "RPAM_ADDRESS", "RPAM_ALLOW_ORIGIN", "RPAM_ALLOW_ANY_ORIGIN", "RPAM_NUM_PROCS",
            "BOKEH_ALLOW_WS_ORIGIN", "RPAM_EXERCISES_FILE")


@pytest.fixture
def clean_env(monkeypatch):
    for name in SETTINGS:
        monkeypatch.delenv(name, raising=False)
    return monkeypatch


def option(cmd, name):
    return cmd[cmd.index(name) + 1]


def test_argv_serves_the_app_with_liveness_and_origins(monkeypatch):
    monkeypatch.delenv("RPAM_ALLOW_ORIGIN", raising=False)
    monkeypatch.delenv("RPAM_ADDRESS", raising=False)
    cmd = serving.argv(port=5123)
    # the served script is inside the package (the wheel serves it from any directory)
    assert cmd[:3] == ["panel", "serve", str(ROOT / "app" / "rpam_explorer" / "serving" / "app.py")]
    assert Path(cmd[2]).exists() and Path(cmd[2]).name == "app.py"  # the page's route: /app
    assert "--liveness" in cmd and cmd[cmd.index("--liveness-endpoint") + 1] == "liveness"
    assert cmd[cmd.index("--port") + 1] == "5123"
    assert cmd[cmd.index("--address") + 1] == "127.0.0.1"
    origins = [cmd[k + 1] for k, a in enumerate(cmd) if a == "--allow-websocket-origin"]
    assert origins == ["localhost:5123", "127.0.0.1:5123"]
    monkeypatch.setenv("RPAM_ALLOW_ORIGIN", "example.org:8080, other.net")
    monkeypatch.setenv("RPAM_ADDRESS", "0.0.0.0")
    cmd = serving.argv(port=5006)
    assert cmd[cmd.index("--address") + 1] == "0.0.0.0"
    origins = [cmd[k + 1] for k, a in enumerate(cmd) if a == "--allow-websocket-origin"]
    assert origins == ["example.org:8080", "other.net"]


def test_argv_builds_each_session_where_its_websocket_connects(clean_env):
    """--reuse-sessions: a page is rendered from a kept session and the session is built
    when its websocket connects (serving.REUSE_SESSIONS), so that with RPAM_NUM_PROCS > 1 a
    session is not built twice (once by the process that served the page, again by the one
    its websocket reached)."""
    assert serving.REUSE_SESSIONS and "--reuse-sessions" in serving.argv()
    clean_env.setenv("RPAM_NUM_PROCS", "2")
    assert "--reuse-sessions" in serving.argv()


def test_argv_honours_num_procs_and_reaps_sessions(clean_env):
    assert option(serving.argv(), "--num-procs") == "1"
    assert option(serving.argv(), "--port") == "5006"
    clean_env.setenv("RPAM_NUM_PROCS", "3")
    clean_env.setenv("RPAM_PORT", " 8080 ")
    cmd = serving.argv()
    assert option(cmd, "--num-procs") == "3" and option(cmd, "--port") == "8080"
    # a closed tab's session is dropped within 20 s: memory stays bounded for a class
    assert int(option(cmd, "--check-unused-sessions")) + int(option(cmd, "--unused-session-lifetime")) <= 20000


BAD_SETTINGS = [
    ("RPAM_NUM_PROCS", "0", "an integer >= 1"),
    ("RPAM_NUM_PROCS", "-1", "an integer >= 1"),
    ("RPAM_NUM_PROCS", "two", "an integer >= 1"),
    ("RPAM_PORT", "0", "an integer 1..65535"),
    ("RPAM_PORT", "65536", "an integer 1..65535"),
    ("RPAM_PORT", "http", "an integer 1..65535"),
    ("RPAM_ALLOW_ORIGIN", "*", "RPAM_ALLOW_ANY_ORIGIN=1"),
    ("RPAM_ALLOW_ORIGIN", "example.org:8080,*:5006", "RPAM_ALLOW_ANY_ORIGIN=1"),
    ("RPAM_ALLOW_ANY_ORIGIN", "yes", "an integer 0..1"),
    # Bokeh would take this list in place of the checked one (bokeh/server/views/ws.py)
    ("BOKEH_ALLOW_WS_ORIGIN", "*", "use RPAM_ALLOW_ORIGIN"),
]


@pytest.mark.parametrize("name, value, allowed", BAD_SETTINGS)
def test_a_bad_setting_stops_with_one_line_and_status_2(clean_env, capsys, name, value, allowed):
    clean_env.setenv(name, value)
    with pytest.raises(serving.ConfigError):
        serving.argv()
    with pytest.raises(SystemExit) as exc:
        serving.main()
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and name in err and allowed in err, err
    shown = value.split(",")[-1] if name == "RPAM_ALLOW_ORIGIN" else value
    assert repr(shown) in err, err


def test_a_bad_setting_from_the_real_command_is_one_line_not_a_traceback():
    env = {k: v for k, v in os.environ.items() if k not in SETTINGS}
    p = subprocess.run([sys.executable, "-m", "app.serve"], cwd=ROOT, env=dict(env, RPAM_NUM_PROCS="two"),
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert p.stderr.strip() == "python -m app.serve: RPAM_NUM_PROCS = 'two' is not allowed: an integer >= 1 (default 1)"


def test_an_argument_to_the_serve_command_is_one_line_not_a_server():
    """python -m app.serve takes its settings from the environment: an argument (--help,
    --port 5007) would be ignored and a server started; it is refused at once instead."""
    for args in (["--help"], ["--port", "5007"]):
        p = subprocess.run([sys.executable, "-m", "app.serve", *args], cwd=ROOT, capture_output=True,
                           text=True, timeout=60)
        assert p.returncode == 2 and p.stdout == "" and len(p.stderr.strip().splitlines()) == 1
        assert p.stderr.startswith(f"python -m app.serve: takes no arguments (given: {' '.join(args)}); ")
        assert "RPAM_PORT" in p.stderr and "rpam explore --help" in p.stderr


@pytest.mark.server
def test_a_server_whose_output_reader_has_gone_stops_on_sigterm():
    """serving.OutputOutlived: python -m app.serve, unbuffered (as the Docker image runs it),
    its output piped to a reader that has read a line and closed the pipe (``| head -1``);
    SIGTERM stops it. Bokeh's handler prints before it stops the loop, and the print raised
    BrokenPipeError: the server went on serving."""
    import signal
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    env = {k: v for k, v in os.environ.items() if k not in SETTINGS}
    proc = subprocess.Popen([sys.executable, "-m", "app.serve"], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, env=dict(env, RPAM_PORT=str(port), PYTHONUNBUFFERED="1"))
    try:
        first = proc.stdout.readline()
        assert first, "the server printed nothing"
        proc.stdout.close()  # the reader gone
        for _ in range(600):  # until it serves (its later lines now go nowhere)
            try:
                with socket.create_connection(("127.0.0.1", port), timeout=0.5):
                    break
            except OSError:
                assert proc.poll() is None, "the server stopped before SIGTERM"
                time.sleep(0.2)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=60) is not None
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_any_origin_only_when_asked_for_explicitly(clean_env):
    with pytest.raises(serving.ConfigError):
        serving.argv(allow_origin="*")
    clean_env.setenv("RPAM_ALLOW_ANY_ORIGIN", "1")
    cmd = serving.argv(allow_origin="*")
    assert option(cmd, "--allow-websocket-origin") == "*"
    # partial wildcards (one host, any port; an address range) are not "any origin"
    clean_env.setenv("RPAM_ALLOW_ANY_ORIGIN", "0")
    assert option(serving.argv(allow_origin="example.org:*"), "--allow-websocket-origin") == "example.org:*"


def test_main_applies_the_nodelay_hook_before_serving(monkeypatch):
    import panel.command

    seen = {}

    def fake_main(cmd=None):
        seen["argv"] = list(sys.argv)
        seen["nodelay"] = is_applied()
        seen["turns"] = turns_hook.is_applied()
        return 0

    monkeypatch.setattr(panel.command, "main", fake_main)
    monkeypatch.setattr(serving, "run_panel_serve", fake_main)
    monkeypatch.setattr(sys, "argv", list(sys.argv))
    # what main sets for the served process is taken back after this test (setenv records
    # the variable's absence; delenv then leaves it unset for main), so that the rest of the
    # suite keeps Bokeh's checks on
    served_only = ("BOKEH_VALIDATE_DOC", "BOKEH_PERFORM_ERROR_DIAGNOSTICS", "BOKEH_RESOURCES")
    for name in served_only:
        monkeypatch.setenv(name, "")
        monkeypatch.delenv(name)
    # and the gc policy (gcpolicy.enable): frozen objects are invisible to gc.get_objects,
    # so a later test counting live Explorers (test_memory.py) would count none
    from rpam_explorer.serving import gcpolicy

    monkeypatch.setitem(gcpolicy._state, "enabled", gcpolicy._state["enabled"])
    # and the Bokeh settings it pins (serving.pin_bokeh_settings)
    from bokeh.settings import settings

    for name in serving.PINNED_SETTINGS:
        monkeypatch.setattr(getattr(settings, name), "_user_value", getattr(settings, name)._user_value)
    assert serving.main(serving.argv(port=5999)) == 0
    assert seen["nodelay"] and seen["turns"] and seen["argv"][:2] == ["panel", "serve"]
    assert [os.environ.get(n) for n in served_only] == ["false", "false", "server"]
    # pinned to what they read: the served process's environment (error diagnostics off)
    assert {n: getattr(settings, n)() for n in serving.PINNED_SETTINGS} == {
        "simple_ids": True, "serialize_include_defaults": False, "perform_error_diagnostics": False}
    assert all(getattr(settings, n).get_value_with_provenance()[1].name == "USER_SET" for n in serving.PINNED_SETTINGS)


GLIBC_LINUX = sys.platform.startswith("linux") and __import__("platform").libc_ver()[0] == "glibc"


def test_glibc_is_recognised_where_it_runs():
    assert serving._glibc() is GLIBC_LINUX


@pytest.mark.skipif(not GLIBC_LINUX, reason="the allocator switch is for glibc Linux only")
def test_the_entry_runs_again_with_glibcs_malloc_once_unless_the_user_chose():
    calls = []

    def execve(path, args, env):
        calls.append((path, args, env))

    env = {"HOME": "/tmp", "RPAM_PORT": "5999"}
    assert serving.exec_with_allocator(env, execve) is True
    (path, args, new_env), = calls
    assert path == sys.executable and args == [sys.executable, *sys.orig_argv[1:]]
    assert new_env == dict(env, PYTHONMALLOC="malloc") and "PYTHONMALLOC" not in env
    # the exec'd process finds it set: no second exec; a value the user set is kept
    for chosen in ("malloc", "pymalloc", "malloc_debug"):
        assert serving.exec_with_allocator(dict(env, PYTHONMALLOC=chosen), execve) is False
    assert len(calls) == 1

    def failing(path, args, env):
        raise PermissionError(13, "Permission denied", path)

    assert serving.exec_with_allocator(env, failing) is False  # serves on, with the allocator it has


def test_no_allocator_switch_off_glibc_linux(monkeypatch):
    monkeypatch.setattr(sys, "platform", "darwin")
    assert serving.exec_with_allocator({}, lambda *a: pytest.fail("exec'd off Linux")) is False
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.setattr(serving, "_glibc", lambda: False)  # musl (Alpine)
    assert serving.exec_with_allocator({}, lambda *a: pytest.fail("exec'd without glibc")) is False


def test_nodelay_hook_is_idempotent_and_wraps_bokehs_handler():
    from bokeh.server.views.ws import WSHandler
    from panel.io.server import WSHandler as PanelWSHandler

    assert apply_nodelay()
    hooked = WSHandler.open
    assert apply_nodelay() and WSHandler.open is hooked  # wrapped once
    assert "set_nodelay" in hooked.__code__.co_names
    assert issubclass(PanelWSHandler, WSHandler)  # Panel's handler calls Bokeh's open


def dockerfile_env(text):
    """Every ENV of the Dockerfile, as a dict."""
    env = {}
    for m in re.finditer(r"^ENV (.+)$", text.replace("\\\n", " "), re.M):
        for tok in shlex.split(m.group(1)):
            key, _, value = tok.partition("=")
            env[key] = value
    return env


RUN_READ_ONLY = "docker run --read-only --tmpfs /tmp -p 5006:5006 -e RPAM_ALLOW_ORIGIN=localhost:5006 rpam"


def test_dockerfile_has_what_the_issue_requires():
    text = (ROOT / "Dockerfile").read_text()
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    # two stages: the wheel built from the source, then installed (not a checkout) at the lock
    assert re.match(r"FROM python:3\.\d+-slim AS build$", lines[0])
    assert re.search(r"^RUN pip wheel .*--no-deps --wheel-dir /wheels \.$", text, re.M)
    final = text[[m.start() for m in re.finditer(r"^FROM ", text, re.M)][-1]:]
    assert re.match(r"FROM python:3\.\d+-slim$", final.splitlines()[0])
    assert re.search(r"^COPY --from=build /wheels /wheels$", final, re.M)
    assert re.search(r'^RUN pip install -c constraints\.txt "\$\(ls /wheels/rpam-\*\.whl\)\[app\]"', final, re.M)
    assert not re.search(r"^COPY (rpam|app)\b", final, re.M) and " -e " not in final
    assert re.search(r"^RUN useradd .*\brpam\b", text, re.M)
    assert re.search(r"^USER rpam$", text, re.M)
    assert "RPAM_ADDRESS=0.0.0.0" in text and "RPAM_ALLOW_ORIGIN=" in text
    assert re.search(r"^HEALTHCHECK .*", text, re.M) and "/liveness" in text
    assert re.search(r'^CMD \["rpam", "explore"\]$', text, re.M)  # the installed command
    assert re.search(r"^EXPOSE 5006$", text, re.M)
    # what the image copies from the build context exists
    for m in re.finditer(r"^COPY (?!--from=)(.+) \S+$", text, re.M):
        for src in shlex.split(m.group(1)):
            assert (ROOT / src).exists(), src
    ignore = (ROOT / ".dockerignore").read_text().split()
    assert ".git" in ignore and "test-artifacts" in ignore and "**/__pycache__" in ignore
    # read-only root filesystem: the command is documented, and every place written at run
    # time (HOME, the XDG dirs, matplotlib's and numba's caches) is under /tmp
    assert f"#   {RUN_READ_ONLY}" in text
    env = dockerfile_env(text)
    assert env["RPAM_NUM_PROCS"] == "1" and env["PYTHONDONTWRITEBYTECODE"] == "1"
    assert "*" not in env["RPAM_ALLOW_ORIGIN"]
    for key in ("HOME", "XDG_CACHE_HOME", "XDG_CONFIG_HOME", "MPLCONFIGDIR", "NUMBA_CACHE_DIR"):
        assert env[key] == "/tmp" or env[key].startswith("/tmp/"), key
    # the run-time ENV comes after USER, so the build (pip, as root) keeps its own HOME
    assert text.index("ENV HOME=/tmp") > text.index("USER rpam")


# --- against the real server --------------------------------------------------------------

def raw_get(port, path, timeout=60):
    """GET ``path`` exactly as written (http.client leaves dots and escapes alone)."""
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    try:
        conn.putrequest("GET", path, skip_accept_encoding=True)
        conn.endheaders()
        r = conn.getresponse()
        return r.status, r.getheader("Location"), r.read()
    finally:
        conn.close()


def log_is_clean(log):
    """No traceback, and no error from running app.py for a session (Bokeh logs no level)."""
    return "Traceback" not in log and "Error running application handler" not in log


def assert_serves_page_and_liveness(s):
    assert raw_get(s.port, "/liveness", timeout=10)[0] == 200
    status, _, body = raw_get(s.port, "/", timeout=120)
    assert status == 200 and b"<title>rpam explorer</title>" in body and b"static/js/bokeh.min.js" in body
    assert raw_get(s.port, "/liveness", timeout=10)[0] == 200
    assert log_is_clean(s.log()), s.log()


@pytest.fixture(scope="module")
def server():
    s = served.start_server()
    try:
        yield s
    finally:
        served.stop_server(s)


@pytest.mark.server
def test_served_app_answers_page_and_liveness(server):
    assert_serves_page_and_liveness(server)


@pytest.mark.server
def test_the_layout_is_chosen_before_the_page_loads_a_script(server):
    """views/a11y.py's PAGE_TEMPLATE: the script that opens a phone's link again with its
    layout comes after the viewport and before the first script the page loads, so that the
    replaced page runs none of BokehJS or Panel."""
    status, _, body = raw_get(server.port, "/", timeout=120)
    assert status == 200
    html = body.decode()
    head = html[:html.index("</head>")]
    choose = head.index('location.replace(location.pathname + (q ? q + "&" : "?") + "layout="')
    assert head.index('<meta name="viewport" content="width=device-width, initial-scale=1">') < choose
    first_src = re.search(r"<script[^>]*\bsrc=", head)
    assert first_src and choose < first_src.start(), head[:2000]
    assert head.count("<title>") == 1 and head.count('rel="icon"') == 1  # Panel's head kept
    # and every shadow root gets the page's style sheet as it is made, before any script runs
    from rpam_explorer.views import a11y

    sheet = head.index("A.sheet.replaceSync(" + json.dumps(a11y.CSS) + ");")
    wrap = head.index("Element.prototype.attachShadow = function (init) {")
    assert choose < sheet < wrap < first_src.start()


def test_a_phones_user_agent_builds_the_phone_layout_and_the_page_reads_the_same_text():
    """views/a11y.py: the server builds a link without a layout in the phone layout where
    the User-Agent says "Mobi" (as MDN advises), and the page's script looks for the same
    text in navigator.userAgent, so that the two agree on what was built."""
    from rpam_explorer.views import a11y

    phones = ["Mozilla/5.0 (iPhone; CPU iPhone OS 18_1 like Mac OS X) AppleWebKit/605.1.15 (KHTML, like Gecko) "
              "Version/18.1 Mobile/15E148 Safari/604.1",
              "Mozilla/5.0 (Linux; Android 10; K) AppleWebKit/537.36 (KHTML, like Gecko) Chrome/131.0.0.0 "
              "Mobile Safari/537.36",
              "Mozilla/5.0 (Android 14; Mobile; rv:133.0) Gecko/133.0 Firefox/133.0"]
    others = [None, "", "Mozilla/5.0 (X11; Linux x86_64) AppleWebKit/537.36 (KHTML, like Gecko) "
              "HeadlessChrome/131.0.0.0 Safari/537.36",
              # an iPad's Safari and an Android tablet's Chrome say no "Mobile": their viewport decides
              "Mozilla/5.0 (Macintosh; Intel Mac OS X 10_15_7) AppleWebKit/605.1.15 (KHTML, like Gecko) "
              "Version/18.1 Safari/605.1.15",
              "Mozilla/5.0 (Linux; Android 10; K) AppleWebKit/537.36 (KHTML, like Gecko) Chrome/131.0.0.0 Safari/537.36"]
    assert [a11y.layout_of_agent(ua) for ua in phones] == ["phone"] * 3
    assert [a11y.layout_of_agent(ua) for ua in others] == [None] * 5
    assert f'navigator.userAgent.indexOf("{a11y.MOBILE_AGENT}") >= 0 ? "phone" : "full"' in a11y.PAGE_TEMPLATE


@pytest.mark.server
@pytest.mark.skipif(not GLIBC_LINUX or "PYTHONMALLOC" in os.environ,
                    reason="glibc Linux, with PYTHONMALLOC not set by whoever runs the tests")
def test_the_served_command_runs_with_glibcs_malloc_in_its_own_process(server):
    environ = Path(f"/proc/{server.proc.pid}/environ").read_bytes().split(b"\0")
    assert b"PYTHONMALLOC=malloc" in environ  # the pid the test started, after its exec
    assert log_is_clean(server.log()), server.log()


def first_line(path, min_len=20):
    """A line of a file that no served asset contains: its first one of min_len characters."""
    return next(ln for ln in Path(path).read_text().splitlines() if len(ln.strip()) >= min_len).encode()


def leak_markers():
    import panel

    import inspect

    import rpam

    files = [ROOT / "app" / "app.py", serving.APP, inspect.getsourcefile(rpam.solve), serving.__file__,
             ROOT / "README.md", ROOT / "pyproject.toml", panel.__file__]
    return [first_line(f) for f in files] + [b"root:x:0:0:"]


# Paths that would leak a source or a system file: the top level, Bokeh's /static
# (bokeh/server/static) and /static/extensions/<name> (Panel's dist folder), the app's own
# routes (/app/..., /liveness), Panel's /components/<module>/<class>/<attribute>/<path>
# (a component's listed resources only), with dots plain, escaped and doubled slashes.
LEAKY_PATHS = [
    "/app.py", "/app/app.py", "/rpam/_solve.py", "/pyproject.toml", "/README.md", "/etc/passwd", "//etc/passwd",
    "/static/../app.py", "/static/%2e%2e/%2e%2e/app/app.py", "/static/..%2f..%2fpyproject.toml",
    "/static/%2e%2e%2f%2e%2e%2f%2e%2e%2f%2e%2e%2f%2e%2e%2f%2e%2e%2f%2e%2e%2f%2e%2e%2fetc%2fpasswd",
    "/static//etc/passwd", "/static/js/../../__init__.py", "/static/js/%2e%2e/%2e%2e/%2e%2e/__init__.py",
    "/static/extensions/../../../../etc/passwd", "/static/extensions/panel/..%2f..%2fpanel%2f__init__.py",
    "/static/extensions/panel/%2e%2e/__init__.py", "/static/extensions/panel//etc/passwd",
    "/static/extensions/panel/bundled/../../__init__.py", "/static/extensions/rpam/app.py",
    "/app/static/../app.py", "/app/..%2fapp.py", "/app/../pyproject.toml", "/liveness/../app.py",
    "/panel-preview/render/app/app.py",
    "/components/..%2f..%2fapp.py", "/components/rpam_explorer.serving/APP/_css/app.py",
    "/components/rpam_explorer.app/x/_css/app.py", "/app/rpam_explorer/app.py", "/rpam_explorer/app.py",
    "/components/panel/Column/_stylesheets/../../../../app/app.py",
    "/components/panel.io.server/ComponentResourceHandler/__file__/server.py",
]


@pytest.mark.server
@pytest.mark.parametrize("path", LEAKY_PATHS)
def test_no_file_is_served_beyond_the_apps_assets(server, path):
    markers = leak_markers()
    status, location, body = raw_get(server.port, path)
    if 300 <= status < 400 and location:  # a redirect may stand, if where it leads serves no file
        status, location, body = raw_get(server.port, location if location.startswith("/") else "/" + location)
    assert status in (400, 403, 404) or 300 <= status < 400, (path, status, body[:200])
    for m in markers:
        assert m not in body, (path, m)


@pytest.mark.server
def test_the_assets_the_page_asks_for_are_served(server):
    status, _, page = raw_get(server.port, "/")
    assert status == 200
    refs = sorted(set(re.findall(rb'(?:src|href)="\.?/?((?:static/|rpam/|favicon)[^"?]*)', page)))
    assert b"static/js/bokeh.min.js" in refs and b"static/extensions/panel/panel.min.js" in refs
    assert b"rpam/favicon.ico" in refs  # the explorer's icon (serving/static.py)
    for ref in refs:
        status, _, body = raw_get(server.port, "/" + ref.decode())
        assert status == 200 and len(body) > 0, ref


def get_with_headers(port, path, headers):
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
    try:
        conn.request("GET", path, headers=headers)
        r = conn.getresponse()
        return r.status, {k.lower(): v for k, v in r.getheaders()}, r.read()
    finally:
        conn.close()


@pytest.mark.server
def test_responses_are_gzipped_and_versioned_static_files_cached_for_a_year(server):
    """issue 32 item 2: the page, its scripts and styles come gzipped to a browser that
    accepts it (the same bytes once decompressed), as they are to one that does not; every
    script and style the page names with a version (``?v=``) may be kept a year; and the
    websocket agrees to permessage-deflate."""
    import gzip

    gz = {"Accept-Encoding": "gzip, deflate"}
    status, head, page = get_with_headers(server.port, "/", gz)
    assert status == 200 and head.get("content-encoding") == "gzip"
    page = gzip.decompress(page)
    assert b"static/js/bokeh.min.js" in page
    refs = sorted(set(re.findall(rb'(?:src|href)="\.?/?(static/[^"]+\.(?:js|css)\?v=[^"]+)"', page)))
    assert any(r.startswith(b"static/js/bokeh.min.js?v=") for r in refs), refs
    import panel

    # the stylesheets Panel's models ask for, with Panel's version
    refs.append(f"static/extensions/panel/css/button.css?v={panel.__version__}".encode())
    for ref in refs:
        path = "/" + ref.decode().replace("&amp;", "&")
        status, head, body = get_with_headers(server.port, path, gz)
        assert status == 200 and head.get("content-encoding") == "gzip", (ref, head)
        plain_status, plain_head, plain = get_with_headers(server.port, path, {"Accept-Encoding": "identity"})
        assert plain_status == 200 and "content-encoding" not in plain_head
        assert gzip.decompress(body) == plain and len(body) < len(plain), ref
        age = re.search(r"max-age=(\d+)", head.get("cache-control", ""))
        assert age and int(age.group(1)) >= 365 * 24 * 3600, (ref, head.get("cache-control"))
    # the websocket: permessage-deflate offered by the browser, agreed by the server
    status, _, page = raw_get(server.port, "/", timeout=120)
    token = re.search(rb'"token":"([^"]+)"', page).group(1).decode()
    conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=30)
    try:
        conn.request("GET", "/app/ws", headers={
            "Upgrade": "websocket", "Connection": "Upgrade", "Sec-WebSocket-Version": "13",
            "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ==", "Sec-WebSocket-Protocol": f"bokeh, {token}",
            "Sec-WebSocket-Extensions": "permessage-deflate; client_max_window_bits",
            "Origin": f"http://127.0.0.1:{server.port}"})
        r = conn.getresponse()
        assert r.status == 101 and "permessage-deflate" in (r.getheader("Sec-WebSocket-Extensions") or "")
    finally:
        conn.close()


@pytest.mark.server
def test_components_route_imports_no_module_named_by_a_client(server):
    # Panel would import the module named in the URL (here: print the Zen of Python)
    status, _, _ = raw_get(server.port, "/components/this/s/_css/x.css")
    assert status == 404
    assert_serves_page_and_liveness(server)  # the log is flushed up to this request
    assert "The Zen of Python" not in server.log()


def websocket_handshake(port, origin):
    """The status of the websocket upgrade of a fresh page's session, sent with ``Origin: origin``."""
    status, _, page = raw_get(port, "/", timeout=120)
    assert status == 200
    token = re.search(rb'"token":"([^"]+)"', page).group(1).decode()
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    try:
        conn.request("GET", "/app/ws", headers={
            "Upgrade": "websocket", "Connection": "Upgrade", "Sec-WebSocket-Version": "13",
            "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ==", "Sec-WebSocket-Protocol": f"bokeh, {token}",
            "Origin": origin})
        return conn.getresponse().status
    finally:
        conn.close()


@pytest.mark.server
def test_a_websocket_from_another_sites_page_is_refused(server):
    # Host is 127.0.0.1:PORT, so both origins are cross-origin and meet the allowed list
    assert websocket_handshake(server.port, "http://attacker.example") == 403
    assert websocket_handshake(server.port, f"http://localhost:{server.port}") == 101  # in the default list
    assert_serves_page_and_liveness(server)
    assert "Refusing websocket connection from Origin 'http://attacker.example'" in server.log()


@pytest.mark.server
def test_serves_with_home_and_the_numba_cache_unwritable():
    s = served.start_server(env={"NUMBA_CACHE_DIR": "/proc/rpam-no-cache", "HOME": "/proc/rpam-nohome",
                                 "XDG_CACHE_HOME": "/proc/rpam-nohome/.cache",
                                 "MPLCONFIGDIR": "/proc/rpam-nohome/matplotlib"})
    try:
        assert_serves_page_and_liveness(s)
    finally:
        served.stop_server(s)


# The explorer in a mount namespace whose root filesystem is read-only and whose /tmp is an
# empty tmpfs, with the Dockerfile's run-time environment: `docker run --read-only --tmpfs
# /tmp` without Docker. Needs root (mount namespaces); skipped elsewhere.
# / read-only and an empty tmpfs on /tmp; what this run needs from the old /tmp (a clone or
# a virtualenv there, as in a CI checkout under /tmp) is bound back read-only. $1: those names.
READ_ONLY_ROOT = (
    'keep="$1"; shift; '
    "mount --make-rprivate / && mkdir -p /mnt && mount --bind /tmp /mnt"
    " && mount -o remount,bind,ro / && mount -t tmpfs -o size=256m tmpfs /tmp || exit 97; "
    'for k in $keep; do mkdir -p "/tmp/$k" && mount --bind "/mnt/$k" "/tmp/$k"'
    ' && mount -o remount,bind,ro "/tmp/$k" || exit 97; done; exec "$@"'
)


def _under_tmp(*paths):
    """The names directly under /tmp that hold any of ``paths`` (space-separated)."""
    names = set()
    for path in paths:
        parts = Path(path).resolve().parts
        if len(parts) > 2 and parts[1] == "tmp":
            names.add(parts[2])
    return " ".join(sorted(names))
DRIVER = """
import json, os, sys, importlib.util
from pathlib import Path
spec = importlib.util.spec_from_file_location("rpam_served_ro", sys.argv[1])
served = importlib.util.module_from_spec(spec); spec.loader.exec_module(served)
served.ARTIFACTS = Path("/tmp/rpam-test-artifacts")
out = {"root_writable": os.access(sys.argv[3], os.W_OK)}
s = served.start_server(env=json.loads(sys.argv[2]))
try:
    for name, path, timeout in (("liveness", "liveness", 10), ("page", "", 120), ("liveness_after", "liveness", 10)):
        with served.urllib.request.urlopen(s.url + path, timeout=timeout) as r:
            out[name] = [r.status, r.read().decode(errors="replace")]
finally:
    served.stop_server(s)
out["log"] = s.log()
out["tmp"] = sorted(os.listdir("/tmp"))
print(json.dumps(out))
"""


@pytest.mark.server
def test_serves_on_a_read_only_root_with_the_dockerfiles_environment():
    if os.geteuid() != 0 or subprocess.run(["unshare", "--mount", "true"], capture_output=True).returncode:
        pytest.skip("needs root and mount namespaces (unshare --mount)")
    env = {k: v for k, v in dockerfile_env((ROOT / "Dockerfile").read_text()).items()
           if not k.startswith("RPAM_") and k != "PYTHONUNBUFFERED"}  # start_server sets those
    p = subprocess.run(
        ["unshare", "--mount", "sh", "-c", READ_ONLY_ROOT, "sh",
         _under_tmp(sys.prefix, sys.executable, ROOT),
         sys.executable, "-c", DRIVER, str(SERVED_PY), json.dumps(env), str(ROOT)],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )
    if p.returncode == 97:
        pytest.skip(f"cannot mount a read-only root here: {p.stderr.strip()}")
    assert p.returncode == 0, p.stderr[-3000:]
    out = json.loads(p.stdout.strip().splitlines()[-1])
    assert out["root_writable"] is False
    assert out["liveness"][0] == out["liveness_after"][0] == 200
    assert out["page"][0] == 200 and "<title>rpam explorer</title>" in out["page"][1]
    assert log_is_clean(out["log"]), out["log"]
    assert "numba-cache" in out["tmp"], out["tmp"]  # the compile cache went where the Dockerfile says


def _wsclient():
    spec = importlib.util.spec_from_file_location("rpam_wsclient", ROOT / "benchmarks" / "wsclient.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


async def _opened(wsclient, server):
    """A protocol session on ``server`` (a served.start_server), as a page opens it: GET the
    page, open its websocket and pull the document. Returns (session, document)."""
    session = wsclient.Session(server.url, timeout=30.0)
    status, _, body = raw_get(server.port, "/", timeout=120)
    assert status == 200
    return session, await session.connect(body.decode())


async def _until_quiet(s, quiet_s):
    """Every message session ``s`` receives until none comes for ``quiet_s`` seconds:
    [(header, content)]."""
    import asyncio

    out = []
    while True:
        try:
            out.append(await asyncio.wait_for(s._read(), quiet_s))
        except asyncio.TimeoutError:
            return out


@pytest.mark.server
def test_a_slider_change_reaches_the_page_as_one_message_with_its_text_box(server):
    """A φ slider change sent over the Bokeh protocol, as the page sends it: the server's
    reply carries the new plot data and the slider's text box value in one PATCH-DOC (not
    one message each), and the readouts follow in one more."""
    import asyncio

    wsclient = _wsclient()

    async def run():
        s = wsclient.Session(server.url, timeout=30.0)
        await s.open()
        try:
            await asyncio.sleep(0.5)
            await _until_quiet(s, 0.3)  # what the page's opening sends is not this test's
            out = []
            for phi in (21.25, 33.5, 40.75):
                await s._send("PATCH-DOC", {"events": [
                    {"kind": "ModelChanged", "model": {"id": s.slider}, "attr": "value", "new": phi}]})
                patches = [json.loads(content)["events"] for header, content in await _until_quiet(s, 0.6)
                           if header["msgtype"] == "PATCH-DOC"]
                out.append((phi, patches))
            return out
        finally:
            await s.close()

    for phi, patches in _run_in_thread(run, 120):
        assert len(patches) == 2, [[(e["kind"], e.get("attr")) for e in p] for p in patches]
        first = patches[0]
        assert any(e["kind"] == "ColumnDataChanged" for e in first)
        assert {"kind": "ModelChanged", "attr": "value", "new": phi} in [
            {k: e.get(k) for k in ("kind", "attr", "new")} for e in first], "the text box is not in it"
        assert not any(e["kind"] == "ColumnDataChanged" for e in patches[1])
        assert any(e.get("attr") == "search" for e in patches[1])  # the link, with the readouts


@pytest.mark.server
def test_a_sessions_readouts_come_with_its_document_not_after_it(server):
    """The first solve's text (the readouts, the cursor's, the notes) is in the document a
    page pulls, not sent in a message of its own TEXT_DELAY_MS later as the text of a
    change is (explorer._later)."""
    wsclient = _wsclient()

    async def run():
        s, doc = await _opened(wsclient, server)
        try:
            later = [e for header, content in await _until_quiet(s, 0.8) if header["msgtype"] == "PATCH-DOC"
                     for e in json.loads(content)["events"]]
        finally:
            await s.close()
        return doc, later

    doc, later = _run_in_thread(run, 120)
    texts = {}
    for d in wsclient._walk(doc):
        a = d.get("attributes", {}) if d.get("type") == "object" else {}
        for c in ("rpam-readout", "rpam-cursor"):
            if c in (a.get("css_classes") or []):
                texts[c] = a.get("text", "")
    assert "Averaged i over" in texts["rpam-readout"], texts
    assert "θ_D = 45" in texts["rpam-cursor"], texts
    assert [e for e in later if e.get("attr") == "text"] == [], later


@pytest.mark.server
def test_a_server_given_a_teachers_file_opens_the_links_of_its_sheets(tmp_path):
    """RPAM_EXERCISES_FILE (serving/catalogue.py) in the served command: the link a sheet of
    the teacher's own exercise holds builds a session whose document asks the student's
    question, with the student's drawn numbers."""
    from .._exercises import OWN

    import rpam

    path = tmp_path / "mine.toml"
    path.write_text(OWN, "utf-8")
    variant = rpam.load_exercises(path)["my-lock"].variant("s01")
    link = "?exercise=my-lock&student=s01"
    wsclient = _wsclient()
    s = served.start_server(env={"RPAM_EXERCISES_FILE": str(path)})
    try:
        async def run():
            session = wsclient.Session(s.url, timeout=30.0)  # the websocket; the link is the page's
            status, _, body = raw_get(s.port, "/" + link, timeout=120)
            assert status == 200
            doc = await session.connect(body.decode())
            await session.close()
            return doc

        doc = _run_in_thread(run, 120)
        assert log_is_clean(s.log()), s.log()
    finally:
        served.stop_server(s)
    texts = " ".join(str(d.get("attributes", {}).get("text", "")) for d in wsclient._walk(doc)
                     if d.get("type") == "object")
    assert f"With b = A/ω = {variant.values['b']:.2f}, below which φ" in texts, texts[:2000]
    assert "not an exercise" not in texts


def _token_session_id(html):
    """The session id inside the page's token (a JWT; its payload is base64 JSON)."""
    import base64

    token = re.search(r'"token":"([^"]+)"', html).group(1)
    payload = token.split(".")[0]
    return json.loads(base64.urlsafe_b64decode(payload + "=" * (-len(payload) % 4)))["session_id"]


@pytest.mark.server
def test_each_page_gets_a_session_of_its_own_built_from_its_link(server):
    """With --reuse-sessions every page still gets its own session: three pages (two links
    with settings, one without) carry three session ids, and the session each websocket
    builds has that page's settings and models of its own; a change in one session reaches
    only that one."""
    import asyncio

    wsclient = _wsclient()
    links = ("?phi=20&h=3", "?phi=42.5", "")

    async def run():
        out, sessions = [], []
        for q in links:
            status, _, body = raw_get(server.port, "/" + q, timeout=120)
            assert status == 200
            html = body.decode()
            s = wsclient.Session(server.url, timeout=30.0)
            doc = await s.connect(html)
            sessions.append(s)
            phi = [d["attributes"]["value"] for d in wsclient._walk(doc)
                   if d.get("type") == "object" and d.get("id") == s.slider]
            out.append((_token_session_id(html), phi, s.source))
        try:
            await asyncio.sleep(0.5)
            for s in sessions:  # what the pages' opening sends is not this test's
                await _until_quiet(s, 0.3)
            changed = await sessions[0].change(27.25)
            others = []
            for s in sessions[1:]:
                try:
                    others.append((await asyncio.wait_for(s._read(), 1.0))[0]["msgtype"])
                except asyncio.TimeoutError:
                    pass
            return out, changed, others
        finally:
            for s in sessions:
                await s.close()

    out, changed, others = _run_in_thread(run, 180)
    ids, phis, sources = zip(*out)
    assert len(set(ids)) == 3, ids
    assert [p for (p,) in phis] == [20.0, 42.5, 35.0]
    assert len(set(sources)) == 3, sources  # each session's own models
    assert changed == changed and changed > 0  # the changed session got its new data
    assert others == [], others  # and no other session got anything
    # the first session of the process was built by the script at once, the later ones in
    # steps (turns.py) while the server went on with the others
    assert len(re.findall(r"session \S+ built in \d{2,} steps", server.log())) >= 2, server.log()
    assert log_is_clean(server.log()), server.log()


def _page_shape(html):
    """A page with what Bokeh makes up per render (the roots' element ids, the id of its
    JSON script) and its token taken out."""
    html = re.sub(r'"token":"[^"]+"', '"token":"<token>"', html)
    html = re.sub(r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}", "<element>", html)
    return re.sub(r"\bp\d+\b", "<id>", html)


def test_pages_of_the_kept_session_are_rendered_once_each_with_its_own_token(monkeypatch):
    """pages.py: Panel renders the kept session's page once; a later GET of it gets that page
    with its own token in place of the first one's. It is rendered again when the document
    gains a model or another class of model, for another session or title, and always for
    the kept session's own page (its own token)."""
    from panel.io import server as panel_server

    from rpam_explorer.patches import pages

    calls = []

    def render(session, resources, title, token=None, **kwargs):
        calls.append(token)
        return f"<html><title>{title}</title><script>{{\"token\":\"{token}\"}}</script> {len(session.document.models)}</html>"

    class Doc:
        def __init__(self, models):
            self.models, self.roots = models, models[:1]

    class Root:
        def __init__(self, k):
            self.id = f"p{k}"

    class Session:
        def __init__(self, models):
            self.token, self.document = "kept-token", Doc(models)

    class Res:
        mode, root_url, absolute = "server", "/", False

    pages.uninstall()
    monkeypatch.setattr(panel_server, "server_html_page_for_session", render)
    assert pages.keep_pages() and pages.keep_pages()  # idempotent
    page = panel_server.server_html_page_for_session
    try:
        kept = Session([Root(1), Root(2)])
        assert page(kept, Res(), "t", token="kept-token") == render(kept, Res(), "t", token="kept-token")
        calls.clear()
        first = page(kept, Res(), "t", token="tok-A")
        second = page(kept, Res(), "t", token="tok-B")
        assert calls == ["tok-A"]  # rendered once
        assert second == first.replace("tok-A", "tok-B") and "tok-A" not in second
        page(kept, Res(), "t", token="kept-token")
        assert calls == ["tok-A", "kept-token"]  # its own page: always Panel's
        page(kept, Res(), "other title", token="tok-C")
        assert calls[-1] == "tok-C"
        kept.document.models.append(Root(3))  # one model more: rendered again
        third = page(kept, Res(), "t", token="tok-D")
        assert calls[-1] == "tok-D" and third.endswith(" 3</html>")
        kept.document.models[-1] = "a model of another class"
        page(kept, Res(), "t", token="tok-E")
        assert calls[-1] == "tok-E"
        other = Session([Root(1), Root(2)])  # another kept session (another process's app)
        page(other, Res(), "t", token="tok-F")
        assert calls[-1] == "tok-F"
        n = len(calls)
        page(other, Res(), "t", token="tok-G")
        assert len(calls) == n
    finally:
        pages.uninstall()
    assert panel_server.server_html_page_for_session is render


@pytest.mark.server
def test_served_pages_differ_only_in_their_token_and_element_ids(server):
    """The served pages (the first after the kept session's, rendered by Panel, and those
    after it, kept by pages.py) are the same page but for their tokens and the ids Bokeh
    makes up per render, and each page's token is its own: a session of its own, with its
    link's settings (checked through the protocol in
    test_each_page_gets_a_session_of_its_own_built_from_its_link)."""
    bodies = []
    for q in ("", "?phi=20", "", "?phi=42.5&h=3"):
        status, _, body = raw_get(server.port, "/" + q, timeout=120)
        assert status == 200
        bodies.append(body.decode())
    assert len({_page_shape(b) for b in bodies}) == 1
    assert len({_token_session_id(b) for b in bodies}) == len(bodies)
    assert "<title>rpam explorer</title>" in bodies[-1] and "static/js/bokeh.min.js" in bodies[-1]
