"""Opening sessions: a class that opens the explorer's link at the same moment.

    python benchmarks/opening.py [--sessions 1 10 40] [--num-procs 1] [--background 3] [--url URL]
                                 [--sources K]

Starts the explorer as the README's serve command does (``python -m app.serve``, with
``--num-procs`` as given; or uses ``--url``, e.g. a proxy in front of several servers),
warms it with two sessions, and measures one open session's φ changes back to back (the
alone p50). Then for each N, N protocol clients (benchmarks/wsclient.py: GET the page, open
the websocket, pull the document; no browser, so only the server is measured) start at the
same moment, twice:

1. with nothing else running: the server's CPU time per session (its CPU time over the
   opening divided by N: creating the session, running the app, serialising the document),
   and the time at which the last of the N had its document;
2. while ``--background`` sessions that were opened before keep changing φ (0.1-0.3 s
   think time): the last open time again, and the p50 / p95 of those changes.

Reports per N: server s/session, last open [s] (alone, with changes), changes p50 / p95 [ms]
and p95 / alone p50, errors (failed opens, changes with no reply, error lines in the server
log), and the server's RSS. Targets (issue 13): <= 0.2 s per session; 40 at once all open
within 10 s, 0 errors; p95 of the changes meanwhile <= 4x the alone p50. Traffic goes to
127.0.0.1 only; every wait is bounded.

The same run's baseline, before and after (``--no-baseline`` skips it): a bare Bokeh page
(a slider and a figure, as in issue 13's report) served by ``bokeh serve``, ``BARE_SESSIONS``
sessions opened one after another by the same client; its server CPU time per session, and
the explorer's per session as a multiple of it. This machine's speed moves by up to 1.7x
within minutes (a fixed pure-Python loop took 360 to 700 ms the same morning), and the
bare page's cost moves with it: the multiple is what compares runs. And the stack's floor,
measured the same way: the design card's minimum in plain Panel (five sliders made from
param parameters and three figures with one line each, ``panel serve`` with the explorer's
server settings), what any session built on Panel's widgets and panes costs at least here.
"""

from __future__ import annotations

import argparse
import asyncio
import importlib.util
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from tornado.httpclient import AsyncHTTPClient, HTTPRequest

ROOT = Path(__file__).resolve().parents[1]


def _load(name, file):
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / file)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


load = _load("rpam_load_bench", "load.py")
wsclient = load.wsclient

TIMEOUT = 120.0
#: Wait after closing sessions before the next measurement: the server reaps them (up to
#: 20 s after they close) and its gc policy collects what they left 10 s after that
#: (app/rpam_explorer/gcpolicy.py; load.reap_wait_s); a class's sessions stay open, so that
#: collection is not part of opening theirs. (It was 13 s until 2026-12-19, too short: the
#: collection of one level's sessions, a pause of 0.2-0.3 s, fell in the next level.)
SETTLE_S = load.reap_wait_s()


class TimedSession(wsclient.Session):
    """A protocol session whose opening is timed: GET (the server creates the session and
    runs the app) and the document pulled over the websocket."""

    async def open_timed(self):
        t0 = time.perf_counter()
        resp = await AsyncHTTPClient().fetch(HTTPRequest(self.base, request_timeout=self.timeout,
                                                         network_interface=self.local_address))
        html = resp.body.decode()
        t_get = time.perf_counter() - t0
        doc = await self.connect(html)
        self.n_models = sum(1 for d in wsclient._walk(doc) if d.get("type") == "object" and "id" in d)
        return t_get, time.perf_counter() - t0


#: Local addresses the clients leave from, in turn (127.0.0.1 ... 127.0.0.SOURCES): one
#: machine's clients then look like a class's many machines to a proxy that hashes the
#: client address (benchmarks/replicas.py). 1: every client from 127.0.0.1.
SOURCES = 1


def source_address(k):
    return None if SOURCES <= 1 else f"127.0.0.{1 + k % SOURCES}"


async def open_many(url, n, errors):
    """n sessions started at the same moment: (sessions, their open times [s])."""
    sessions = [TimedSession(url, timeout=TIMEOUT, local_address=source_address(k)) for k in range(n)]

    async def one(s):
        try:
            return (await s.open_timed())[1]
        except Exception as exc:
            errors.append(f"open: {type(exc).__name__}: {exc}")
            return float("nan")

    times = await asyncio.gather(*(one(s) for s in sessions))
    return sessions, times


async def close_all(sessions):
    for s in sessions:
        await s.close()


async def changer(s, stop, out, seed):
    rng = random.Random(seed)
    k = 0
    while not stop.is_set():
        out.append(await s.change(20.25 + ((seed * 7 + k) % 60) * 0.5))
        k += 1
        try:
            await asyncio.wait_for(stop.wait(), 0.1 + 0.2 * rng.random())
        except asyncio.TimeoutError:
            pass


def pct(xs, q):
    return load.pct(xs, q) if xs else float("nan")


#: The bare Bokeh page of the baseline: a slider and a figure with one line. (The slider's
#: range and the source's name are those the protocol client looks for in the explorer.)
BARE_APP = """
from bokeh.io import curdoc
from bokeh.layouts import column
from bokeh.models import ColumnDataSource, Slider
from bokeh.plotting import figure

source = ColumnDataSource({"x": [0.0, 1.0, 2.0], "y": [0.0, 1.0, 0.0]}, name="theta-double-shearing")
fig = figure(height=300)
fig.line("x", "y", source=source)
curdoc().add_root(column(Slider(start=0.5, end=90, value=35, step=0.5, title="phi"), fig))
"""
BARE_SESSIONS = 20


#: The same run's second baseline, the stack's floor: the design card's minimum in plain Panel
#: (the five sliders made from param parameters, three figures with one line each; no solve,
#: no legend, no tab), served by ``panel serve`` with the explorer's server settings (Panel's
#: --reuse-sessions, Bokeh's document validation off). What a session of anything built on
#: Panel's widgets and panes costs at least on this machine.
PANEL_APP = """
import panel as pn
import param
from bokeh.models import ColumnDataSource
from bokeh.plotting import figure


class Minimal(pn.viewable.Viewer):
    phi = param.Number(35.0, bounds=(0.5, 90), step=0.5, label="φ [°]")
    h = param.Number(1.0, bounds=(0, 10), step=0.1, label="h [-]")
    theta0 = param.Number(0.0, bounds=(-90, 90), step=0.5, label="θ_T⁰ [°]")
    A = param.Number(0.1257, bounds=(0.001, 1), step=0.001, label="A [1/s]")
    omega = param.Number(0.05, bounds=(0, 1), step=0.01, label="ω [rad/s]")

    def __init__(self, **params):
        super().__init__(**params)
        self.figures = []
        for k, title in enumerate(("strain circle", "θ_T against θ_D", "i against t")):
            src = ColumnDataSource({"x": [0.0, 1.0, 2.0], "y": [0.0, 1.0, 0.0]},
                                   name="theta-double-shearing" if k == 1 else f"s{k}")
            fig = figure(height=300, title=title, sizing_mode="stretch_width")
            fig.line("x", "y", source=src)
            self.figures.append(fig)
        self.widgets = [pn.widgets.FloatSlider.from_param(self.param[p])
                        for p in ("phi", "h", "theta0", "A", "omega")]

    def __panel__(self):
        return pn.Row(pn.Column(*self.widgets, width=300),
                      pn.Column(*(pn.pane.Bokeh(f, sizing_mode="stretch_width") for f in self.figures),
                                sizing_mode="stretch_width"))


Minimal().servable()
"""


async def _bare_opens(url, n):
    sessions = []
    for _ in range(n):
        s = TimedSession(url, timeout=TIMEOUT)
        await s.open_timed()
        sessions.append(s)
    return sessions


def _server(kind, script, port):
    origin = ["--port", str(port), "--address", "127.0.0.1", "--allow-websocket-origin", f"127.0.0.1:{port}"]
    if kind == "bare":
        return [sys.executable, "-m", "bokeh", "serve", str(script), *origin]
    return [sys.executable, "-m", "panel", "serve", str(script), *origin, "--reuse-sessions"]


def page_baseline(tmp, kind="bare"):
    """(server CPU s per session, Bokeh models) of the bare Bokeh page (``kind`` "bare") or
    the minimal Panel page ("panel"), BARE_SESSIONS opened one after another (after two to
    warm it), closed after."""
    script = Path(tmp) / f"{kind}.py"
    script.write_text(BARE_APP if kind == "bare" else PANEL_APP)
    port = load.latency.free_port()
    env = dict(os.environ) if kind == "bare" else dict(os.environ, BOKEH_VALIDATE_DOC="false")
    proc = subprocess.Popen(_server(kind, script, port), env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}/{kind}/"
    try:
        load.latency.wait_http(url, proc)

        async def measure():
            AsyncHTTPClient.configure(None, max_clients=1000)
            warm = await _bare_opens(url, 2)
            c0 = load.cpu_s(proc.pid)
            sessions = await _bare_opens(url, BARE_SESSIONS)
            per = (load.cpu_s(proc.pid) - c0) / BARE_SESSIONS
            await close_all(warm + sessions)
            return per, sessions[0].n_models

        return asyncio.run(measure())
    finally:
        proc.terminate()
        proc.wait(15)


async def run(args, url, pid, log_path):
    AsyncHTTPClient.configure(None, max_clients=1000)
    errors: list[str] = []
    # warm-up: the first sessions compile and import what later ones reuse
    warm, _ = await open_many(url, 2, errors)
    alone_s = warm[0]
    for k in range(5):
        await alone_s.change(30.25 + k)
    alone = [await alone_s.change(25.25 + 0.5 * k) for k in range(30)]
    a50 = statistics.median(alone)
    print(f"one session alone: {warm[0].n_models} models, {warm[0].doc_bytes / 1e6:.3f} MB of document JSON; "
          f"φ change p50 {a50:.1f} ms, p95 {pct(alone, 0.95):.1f} ms")
    await close_all(warm)
    per_session = []  # (N, server s/session)
    bg, _ = await open_many(url, args.background, errors)
    print(f"{'N':>4s} {'srv s/sess':>10s} {'last open s':>11s} {'with changes':>12s} "
          f"{'chg p50':>8s} {'chg p95':>8s} {'p95/alone':>9s} {'errors':>6s} {'RSS MB':>7s}")
    for n in args.sessions:
        errs: list[str] = []
        lines_before = len(log_path.read_text(errors="replace").splitlines()) if log_path else 0
        c0 = load.cpu_s(pid) if pid else float("nan")
        sessions, times = await open_many(url, n, errs)
        per = (load.cpu_s(pid) - c0) / n if pid else float("nan")
        last = max(times)
        await close_all(sessions)
        await asyncio.sleep(SETTLE_S)
        stop, lat = asyncio.Event(), []
        tasks = [asyncio.create_task(changer(s, stop, lat, 1 + k)) for k, s in enumerate(bg)]
        await asyncio.sleep(0.5)
        sessions, times2 = await open_many(url, n, errs)
        stop.set()
        await asyncio.gather(*tasks)
        await close_all(sessions)
        last2 = max(times2)
        timed_out = sum(1 for x in lat if x != x)
        lat = [x for x in lat if x == x]
        log_errs = []
        if log_path:
            log_errs = load.server_errors(log_path.read_text(errors="replace").splitlines()[lines_before:])
        n_err = len(errs) + timed_out + len(log_errs)
        p50, p95 = (statistics.median(lat), pct(lat, 0.95)) if lat else (float("nan"),) * 2
        rss = load.rss_mb(pid) if pid else float("nan")
        per_session.append((n, per))
        print(f"{n:4d} {per:10.3f} {last:11.2f} {last2:12.2f} {p50:8.1f} {p95:8.1f} {p95 / a50:9.2f} "
              f"{n_err:6d} {rss:7.0f}", flush=True)
        for e in (errs + log_errs)[:5]:
            print(f"     error: {e[:400]}")
        await asyncio.sleep(SETTLE_S)
    await close_all(bg)
    return per_session


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sessions", type=int, nargs="+", default=[1, 10, 40])
    ap.add_argument("--num-procs", type=int, default=1, help="server processes (panel --num-procs)")
    ap.add_argument("--background", type=int, default=3,
                    help="open sessions changing φ while the N open (default 3)")
    ap.add_argument("--url", help="measure this server instead of starting one (no CPU or RSS figures)")
    ap.add_argument("--no-baseline", action="store_true",
                    help="skip the bare Bokeh page and the minimal Panel page measured before and after "
                         "(the same run's baselines)")
    ap.add_argument("--sources", type=int, default=1,
                    help="clients leave from 127.0.0.1 ... 127.0.0.K in turn (default 1), for a proxy "
                         "that hashes the client address")
    args = ap.parse_args(argv)
    global SOURCES
    SOURCES = max(1, min(args.sources, 254))
    with tempfile.TemporaryDirectory() as tmp:
        if args.url:
            print(f"explorer at {args.url}")
            asyncio.run(run(args, args.url.rstrip("/") + "/", None, None))
            return 0
        base = [] if args.no_baseline else [page_baseline(tmp)]
        floor = [] if args.no_baseline else [page_baseline(tmp, "panel")]
        if base:
            print(f"baseline: a bare Bokeh page ({base[0][1]} models, bokeh serve), {base[0][0]:.4f} s "
                  f"of server time per session ({BARE_SESSIONS} one after another)")
            print(f"floor: the design card's minimum in plain Panel ({floor[0][1]} models, panel serve), "
                  f"{floor[0][0]:.4f} s per session ({floor[0][0] / base[0][0]:.1f} bare pages)")
        log_path = Path(tmp) / "server.log"
        proc, url = load.start_explorer(args.num_procs, log_path)
        try:
            print(f"explorer: python -m app.serve, --num-procs {args.num_procs}; idle RSS "
                  f"{load.rss_mb(proc.pid):.0f} MB")
            per_session = asyncio.run(run(args, url, proc.pid, log_path))
        finally:
            load.stop_explorer(proc)
        if base:
            base.append(page_baseline(tmp))
            floor.append(page_baseline(tmp, "panel"))
            b = (base[0][0] + base[1][0]) / 2
            f = (floor[0][0] + floor[1][0]) / 2
            print(f"baseline after: {base[1][0]:.4f} s per session; the explorer's server time per session "
                  f"in bare pages (their mean, {b:.4f} s): "
                  + ", ".join(f"N = {n}: {per / b:.1f}" for n, per in per_session))
            print(f"floor after: {floor[1][0]:.4f} s per session; the explorer's in minimal Panel pages "
                  f"(their mean, {f:.4f} s): " + ", ".join(f"N = {n}: {per / f:.1f}" for n, per in per_session))
    print("targets: <= 0.2 s of server time per session; N = 40 all open within 10 s with 0 errors; "
          "changes meanwhile p95 <= 4x the alone p50")
    return 0


if __name__ == "__main__":
    sys.exit(main())
