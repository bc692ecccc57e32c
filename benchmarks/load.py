"""Load test of the served explorer: N concurrent headless-Chromium sessions moving sliders.

    python benchmarks/load.py [--sessions 10 25 50] [--seconds 30] [--think 2.0] [--num-procs 1] [--pin]
                               [--light [--browsers 3]]

Starts the explorer the way the Dockerfile does (``python -m app.serve``, the one serve
module, here with ``--num-procs`` as given), and, in the same run, the stock bare Bokeh
page of benchmarks/latency.py as the floor (one session, back-to-back changes). Then, for
each N, opens N sessions (one browser context each, in Debian's /usr/bin/chromium, at most
five loading at a time), and once all are open has every session move the φ slider in a
loop for ``--seconds``, waiting a random think time (uniform in [0.5, 1.5] x ``--think`` s,
like a class of students) before the first change and between changes (so the sessions do
not all send their first change in the same millisecond). Each change is timed inside the page exactly as
the latency benchmark times it: from setting the slider model's value to the new θ_T and i
data of every model having arrived and repainted. Reports per N: changes measured, p50/p95
latency, the ratios to the floor's p50 and p95, errors (timed-out updates, page errors,
failed or external requests, error lines in the server log), the server's RSS and its CPU
use over the level (100% = one core busy). The browsers run on the same machine as the
server (a class's run on their own): the CPU column says which side is the limit, and
``--pin`` puts the server on CPU 0 and the browsers on the others. Target for N = 50: no
errors and p95 <= 3x the floor. Traffic goes to 127.0.0.1 only; every loop is bounded.

``--light``: of the N sessions, only ``--browsers`` (default 3) are Chromium pages, timed as
above; the others are light clients (benchmarks/wsclient.py) that speak the Bokeh protocol
over a websocket as the page does, move φ with the same think times and draw nothing, so
the server carries N sessions' work while this machine's cores are not spent painting N
pages (a class's browsers run on their own machines). Their own time (change sent to new
data received) is reported too: the server's share of a change.
"""

from __future__ import annotations

import argparse
import asyncio
import importlib.util
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("rpam_latency_bench", ROOT / "benchmarks" / "latency.py")
latency = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(latency)
_spec = importlib.util.spec_from_file_location("rpam_wsclient", ROOT / "benchmarks" / "wsclient.py")
wsclient = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(wsclient)

# One session's loop, inside the page: change and time it as latency.py does, then think.
LOOP = """async ([sliderSel, watch, seconds, think, seed]) => {""" + latency.SETUP + """
  let x = seed;
  const rand = () => { x = (x * 1103515245 + 12345) % 2147483648; return x / 2147483648; };
  const out = [];
  await new Promise((r) => setTimeout(r, think * 1000 * (0.5 + rand())));  // staggered start
  const stop = performance.now() + seconds * 1000;
  let k = 0;
  while (performance.now() < stop) {
    const v = 20 + ((seed * 7 + k++) % 60) * 0.5 + 0.25;  // a new phi each time: a new solve
    out.push(await change(v, 15000));
    await new Promise((r) => setTimeout(r, think * 1000 * (0.5 + rand())));
  }
  return out;
}"""

READY = ("() => window.Bokeh && Bokeh.documents.length && "
         "Bokeh.documents[0].get_model_by_name('theta-double-shearing') && "
         "Bokeh.documents[0].get_model_by_name('theta-double-shearing').data.ys.length > 0")
WATCH = [[f"{plot}-{m}", "data"] for plot in ("theta", "i")
         for m in ("double-shearing", "revised-double-shearing", "cosserat", "free-rotating")] + [
    ["i-bounds", "data"]]


def _family(pid):
    """A process and its children (the --num-procs workers)."""
    pids = [pid]
    try:
        out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout
        pids += [int(p) for p in out.split()]
    except OSError:
        pass
    return pids


def rss_mb(pid):
    """Resident memory [MB] of a process and its children."""
    total = 0
    for p in _family(pid):
        try:
            for line in Path(f"/proc/{p}/status").read_text().splitlines():
                if line.startswith("VmRSS:"):
                    total += int(line.split()[1])
        except OSError:
            pass
    return total / 1024


def cpu_s(pid):
    """CPU time [s] used so far by a process and its children."""
    total = 0
    for p in _family(pid):
        try:
            fields = Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()
            total += int(fields[11]) + int(fields[12])  # utime, stime (after the command name)
        except (OSError, IndexError, ValueError):
            pass
    return total / os.sysconf("SC_CLK_TCK")


def pct(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q * (len(xs) - 1))))]


def server_errors(lines):
    """The errors in server log lines: each traceback as one entry (its last line, the
    exception, first), and every other ERROR line."""
    out, block = [], None
    for ln in lines:
        if block is not None:
            if ln.startswith((" ", "\t")) or not ln.strip():
                block.append(ln)
                continue
            block.append(ln)  # the exception line ends the traceback
            out.append(" | ".join([block[-1]] + [b.strip() for b in block[:-1]]))
            block = None
            continue
        if "Traceback (most recent call last)" in ln:
            block = [ln]
        elif " ERROR" in ln or "Exception" in ln:
            out.append(ln)
    if block is not None:
        out.append(" | ".join(b.strip() for b in block))
    return out


def reap_wait_s():
    """How long after its last session closed the server has reaped them all and collected
    what they left (the serve settings): a session is reaped at most CHECK_UNUSED_MS +
    UNUSED_LIFETIME_MS after it closed, and the gc policy's full collection runs
    COLLECT_DELAY_S after a reap (gcpolicy.py). Reading the RSS before that collection
    counts the garbage of the last sessions reaped (seen: +40 MB in one reading, gone in
    the next)."""
    sys.path[:0] = [str(ROOT / "app"), str(ROOT)]  # the explorer's package, and rpam next to it
    from rpam_explorer.serving.gcpolicy import COLLECT_DELAY_S
    from rpam_explorer.serving import CHECK_UNUSED_MS, UNUSED_LIFETIME_MS

    return (CHECK_UNUSED_MS + UNUSED_LIFETIME_MS) / 1000 + COLLECT_DELAY_S + 2.0


def start_explorer(num_procs, log_path, cpus=None):
    """``python -m app.serve`` on a free port (on the CPUs ``cpus`` only, if given)."""
    port = latency.free_port()
    env = dict(os.environ, RPAM_PORT=str(port), RPAM_NUM_PROCS=str(num_procs))
    log = open(log_path, "w")
    pin = (lambda: os.sched_setaffinity(0, cpus)) if cpus else None
    proc = subprocess.Popen([sys.executable, "-m", "app.serve"], cwd=ROOT, env=env,
                            stdout=log, stderr=subprocess.STDOUT, preexec_fn=pin)
    latency.wait_http(f"http://127.0.0.1:{port}/liveness", proc)
    return proc, f"http://127.0.0.1:{port}/"


def stop_explorer(proc):
    """Stop the server and, with --num-procs N, its forked workers (which outlive a
    terminated parent: left running, they held memory after the benchmark ended)."""
    for pid in _family(proc.pid)[1:]:
        try:
            os.kill(pid, 15)
        except OSError:
            pass
    proc.terminate()
    proc.wait(15)


async def one_session(browser, url, seconds, think, seed, errors, ready, go):
    """Open one session, report it ready, wait for the common start, then run the loop."""
    ctx = await browser.new_context(viewport={"width": 1400, "height": 1000})
    page = await ctx.new_page()
    page.on("pageerror", lambda e: errors.append(f"pageerror: {e}"))
    page.on("requestfailed", lambda r: errors.append(f"requestfailed: {r.url}"))
    page.on("request", lambda r: None if r.url.startswith(("http://127.0.0.1", "ws://127.0.0.1", "data:", "blob:"))
            else errors.append(f"external: {r.url}"))
    try:
        try:
            await page.goto(url, timeout=300_000)
            await page.wait_for_function(READY, timeout=300_000)
        finally:
            ready()
        await go.wait()
        return await page.evaluate(LOOP, [latency.EXPLORER_SLIDER, WATCH, seconds, think, seed])
    except Exception as exc:  # a session that could not even run counts as an error
        errors.append(f"session {seed}: {type(exc).__name__}: {exc}")
        return []
    finally:
        await ctx.close()


async def light_session(url, seconds, think, seed, errors, ready, go):
    """A session without a browser (wsclient): open it, then the same loop as the pages."""
    import random

    rng = random.Random(seed)
    s = wsclient.Session(url, timeout=15.0)
    out = []
    try:
        try:
            await s.open()
        finally:
            ready()
        await go.wait()
        await asyncio.sleep(think * (0.5 + rng.random()))  # staggered start, as the pages
        stop, k = time.monotonic() + seconds, 0
        while time.monotonic() < stop:
            out.append(await s.change(20 + ((seed * 7 + k) % 60) * 0.5 + 0.25))
            k += 1
            await asyncio.sleep(think * (0.5 + rng.random()))
    except Exception as exc:
        errors.append(f"light session {seed}: {type(exc).__name__}: {exc}")
    finally:
        await s.close()
    return out


async def run_level(browser, url, n, seconds, think, browsers=None):
    """Open n sessions (at most 5 loading at a time), then start every loop at once.
    ``browsers``: how many of them are Chromium pages (all when None), the rest light
    clients. Returns the pages' times, the light clients' times, timeouts, errors and the
    time it took to open them all."""
    errors: list[str] = []
    go = asyncio.Event()
    loading = asyncio.Semaphore(5)
    left = [n]
    pages = n if browsers is None else min(browsers, n)

    def ready():
        loading.release()
        left[0] -= 1
        if left[0] == 0:
            go.set()

    async def session(k):
        await loading.acquire()
        if k < pages:
            return await one_session(browser, url, seconds, think, 1 + k, errors, ready, go)
        return await light_session(url, seconds, think, 1 + k, errors, ready, go)

    t0 = time.monotonic()
    tasks = [asyncio.create_task(session(k)) for k in range(n)]
    await go.wait()
    t_open = time.monotonic() - t0
    lat = await asyncio.gather(*tasks)
    flat = [x for xs in lat[:pages] for x in xs]
    light = [x for xs in lat[pages:] for x in xs]
    timed_out = sum(1 for x in flat + light if x != x)
    return ([x for x in flat if x == x], [x for x in light if x == x], timed_out, errors, t_open)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sessions", type=int, nargs="+", default=[10, 25, 50])
    ap.add_argument("--seconds", type=float, default=30.0, help="loop time per level (default 30)")
    ap.add_argument("--think", type=float, default=2.0, help="mean think time between changes [s]")
    ap.add_argument("--num-procs", type=int, default=1, help="server processes (panel --num-procs)")
    ap.add_argument("--pin", action="store_true",
                    help="server on CPU 0, the browsers on the other CPUs (the clients of a class "
                         "run on their own machines; here they share this one)")
    ap.add_argument("--light", action="store_true",
                    help="all sessions but --browsers are light protocol clients (no painting)")
    ap.add_argument("--browsers", type=int, default=3,
                    help="with --light: Chromium sessions among the N (default 3), timed to repaint")
    args = ap.parse_args(argv)
    if args.browsers < 1:
        ap.error(f"--browsers = {args.browsers} is not allowed: at least 1")
    server_cpus = None
    if args.pin:
        cpus = sorted(os.sched_getaffinity(0))
        if len(cpus) < 2:
            ap.error("--pin needs at least 2 CPUs")
        server_cpus = {cpus[0]}
        os.sched_setaffinity(0, set(cpus[1:]))  # this script and the browsers it launches
    from playwright.async_api import async_playwright
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp:
        # the floor, measured in this run: stock bare Bokeh, one session, back to back
        with sync_playwright() as pw:
            b = pw.chromium.launch(executable_path=latency.CHROMIUM, args=latency.ARGS)
            proc, url = latency.start_bare(tmp, nodelay=False)
            try:
                values = [35.0 - 0.5 * (k + 1) for k in range(35)]
                ready = ("() => window.Bokeh && Bokeh.documents.length && "
                         "Bokeh.documents[0].get_model_by_name('bench-slider')")
                floor = latency.measure(b, url, {"name": "bench-slider"}, [["bench-title", "text"]],
                                        values, ready)[5:]
            finally:
                proc.terminate()
                proc.wait(10)
                b.close()
        f50, f95 = statistics.median(floor), pct(floor, 0.95)
        print(f"floor: bare Bokeh page, stock, one session: p50 {f50:.1f} ms, p95 {f95:.1f} ms")

        log_path = Path(tmp) / "server.log"
        proc, url = start_explorer(args.num_procs, log_path, server_cpus)
        try:
            where = (f"server on CPU {sorted(server_cpus)}, browsers on {sorted(os.sched_getaffinity(0))}"
                     if server_cpus else "server and browsers share every CPU")
            print(f"explorer: python -m app.serve, --num-procs {args.num_procs}; {where}; "
                  f"idle RSS {rss_mb(proc.pid):.0f} MB; think time {args.think:g} s, "
                  f"{args.seconds:g} s per level")
            if args.light:
                print(f"{args.browsers} of the N sessions are Chromium pages (p50, p95: slider to "
                      f"repaint); the others are light protocol clients (light p50/p95: slider to "
                      f"data received)")
            print(f"{'N':>4s} {'changes':>8s} {'p50 ms':>8s} {'p95 ms':>8s} {'p50/f50':>8s} "
                  f"{'p95/f95':>8s} {'p95/f50':>8s} {'errors':>7s} {'RSS MB':>7s} {'open s':>7s} {'srv CPU':>8s}"
                  + (f" {'light n':>8s} {'light p50':>9s} {'light p95':>9s}" if args.light else ""))

            async def levels():
                async with async_playwright() as pw:
                    browser = await pw.chromium.launch(executable_path=latency.CHROMIUM,
                                                       args=latency.ARGS)
                    try:
                        for n in args.sessions:
                            lines_before = len(log_path.read_text(errors="replace").splitlines())
                            c0, w0 = cpu_s(proc.pid), time.monotonic()
                            xs, light, timed_out, errors, wall = await run_level(
                                browser, url, n, args.seconds, args.think,
                                args.browsers if args.light else None)
                            busy = (cpu_s(proc.pid) - c0) / (time.monotonic() - w0) * 100
                            log_lines = log_path.read_text(errors="replace").splitlines()[lines_before:]
                            errs = server_errors(log_lines)
                            n_err = timed_out + len(errors) + len(errs)
                            p50, p95 = (statistics.median(xs), pct(xs, 0.95)) if xs else (float("nan"),) * 2
                            print(f"{n:4d} {len(xs):8d} {p50:8.1f} {p95:8.1f} {p50 / f50:8.2f} "
                                  f"{p95 / f95:8.2f} {p95 / f50:8.2f} {n_err:7d} {rss_mb(proc.pid):7.0f} "
                                  f"{wall:7.1f} {busy:7.0f}%"
                                  + (f" {len(light):8d} {statistics.median(light):9.1f} "
                                     f"{pct(light, 0.95):9.1f}" if light else ""), flush=True)
                            for e in (errors + errs)[:5]:
                                print(f"     error: {e[:600]}")
                            if timed_out:
                                print(f"     {timed_out} updates did not arrive within 15 s")
                    finally:
                        await browser.close()

            asyncio.run(levels())
        finally:
            stop_explorer(proc)
    print("target for N = 50: 0 errors and p95 <= 3x the floor")
    return 0


if __name__ == "__main__":
    sys.exit(main())
