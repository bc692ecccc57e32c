"""Soak test of the served explorer: open and close many browser sessions, watch server memory.

    python benchmarks/soak.py [--sessions 200] [--warmup 20] [--concurrent 10]

Starts the explorer the way the Dockerfile does (``python -m app.serve``, whose argv sets
``--check-unused-sessions`` and ``--unused-session-lifetime`` so closed sessions are
reaped), warms it up with ``--warmup`` sessions, then opens ``--sessions`` more in waves of
``--concurrent`` (one browser context each, Debian's /usr/bin/chromium, 127.0.0.1 only).
Each session waits for its plots, moves the φ slider once and closes. After each 50 the
script waits for the server to reap the closed sessions and collect what they left, and
reads the server's RSS.
Prints the RSS after warm-up, after every 50 sessions, and the growth per 100 sessions
against the target of at most 5 MB per 100 sessions, from the first and last readings and,
less sensitive to any one reading, as the least-squares slope through all of them.
Also prints the server's Python allocator (``python -m app.serve`` runs itself with
PYTHONMALLOC=malloc on glibc Linux, serving.exec_with_allocator; set PYTHONMALLOC=pymalloc
to soak Python's default). Bounded: every wait has a timeout.
"""

from __future__ import annotations

import argparse
import asyncio
import importlib.util
import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _load(name):
    spec = importlib.util.spec_from_file_location(f"rpam_bench_{name}", ROOT / "benchmarks" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


load = _load("load")


def allocator(pid):
    """The server's PYTHONMALLOC as its process sees it ("pymalloc" when unset: Python's default)."""
    try:
        env = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
    except OSError:
        return "unknown"
    found = [e.split(b"=", 1)[1].decode() for e in env if e.startswith(b"PYTHONMALLOC=")]
    return found[0] if found else "pymalloc"


def slope_per_100(rows):
    """Least-squares growth [MB per 100 sessions] through (sessions, RSS) readings, with its
    standard error (nan for fewer than 3 readings)."""
    import numpy as np

    n, r = (np.array(v, float) for v in zip(*rows))
    if len(n) < 2 or np.ptp(n) == 0:
        return float("nan"), float("nan")
    k, c = np.polyfit(n, r, 1)
    if len(n) < 3:
        return 100 * k, float("nan")
    res = r - (k * n + c)
    se = np.sqrt(res @ res / (len(n) - 2) / ((n - n.mean()) ** 2).sum())
    return 100 * k, 100 * se


async def one(browser, url, seed, errors):
    ctx = await browser.new_context(viewport={"width": 1200, "height": 900})
    page = await ctx.new_page()
    page.on("pageerror", lambda e: errors.append(f"pageerror: {e}"))
    try:
        await page.goto(url, timeout=120_000)
        await page.wait_for_function(load.READY, timeout=120_000)
        await page.evaluate(load.LOOP, [load.latency.EXPLORER_SLIDER, load.WATCH, 0.001, 0.0, seed])
    except Exception as exc:
        errors.append(f"session {seed}: {type(exc).__name__}: {exc}")
    finally:
        await ctx.close()


async def soak(url, pid, args, log_path):
    from playwright.async_api import async_playwright

    wait = load.reap_wait_s()
    errors: list[str] = []
    rows = []
    async with async_playwright() as pw:
        browser = await pw.chromium.launch(executable_path=load.latency.CHROMIUM, args=load.latency.ARGS)
        try:
            async def wave(start, count):
                for k in range(start, start + count, args.concurrent):
                    m = min(args.concurrent, start + count - k)
                    await asyncio.gather(*(one(browser, url, 1 + k + j, errors) for j in range(m)))

            t0 = time.monotonic()
            await wave(0, args.warmup)
            await asyncio.sleep(wait)
            base = load.rss_mb(pid)
            rows.append((0, base))
            print(f"after warm-up ({args.warmup} sessions, reaped): RSS {base:.1f} MB", flush=True)
            done = 0
            while done < args.sessions:
                step = min(50, args.sessions - done)
                await wave(args.warmup + done, step)
                done += step
                await asyncio.sleep(wait)
                rss = load.rss_mb(pid)
                rows.append((done, rss))
                print(f"after {done:4d} more sessions (reaped): RSS {rss:.1f} MB "
                      f"({rss - base:+.1f} MB), {time.monotonic() - t0:.0f} s", flush=True)
        finally:
            await browser.close()
    log = log_path.read_text(errors="replace")
    server_errors = load.server_errors(log.splitlines())
    live = re.findall(r"live sessions: (\d+)", log)
    return rows, errors, server_errors, live


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sessions", type=int, default=200)
    ap.add_argument("--warmup", type=int, default=20)
    ap.add_argument("--concurrent", type=int, default=10)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        log_path = Path(tmp) / "server.log"
        proc, url = load.start_explorer(1, log_path)
        try:
            print(f"explorer: python -m app.serve (allocator {allocator(proc.pid)}); "
                  f"idle RSS {load.rss_mb(proc.pid):.1f} MB; "
                  f"closed sessions reaped and collected within {load.reap_wait_s():.0f} s")
            rows, errors, server_errors, live = asyncio.run(soak(url, proc.pid, args, log_path))
        finally:
            proc.terminate()
            proc.wait(15)
    (n0, r0), (n1, r1) = rows[0], rows[-1]
    per100 = (r1 - r0) / max(n1 - n0, 1) * 100
    print(f"RSS growth: {r1 - r0:+.1f} MB over {n1 - n0} sessions = {per100:+.2f} MB per 100 sessions "
          f"(target <= 5 MB per 100): {'met' if per100 <= 5 else 'MISSED'}")
    fit, se = slope_per_100(rows)
    print(f"least-squares growth through all {len(rows)} readings: {fit:+.2f} ± {se:.2f} MB per 100 "
          f"sessions: {'met' if fit <= 5 else 'MISSED'}")
    print(f"errors: {len(errors)} in the browser, {len(server_errors)} in the server log")
    for e in (errors + server_errors)[:5]:
        print(f"  {e[:800]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
