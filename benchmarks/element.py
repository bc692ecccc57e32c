"""The element view's time cursor in headless Chromium: repaint time, play frame rate, and
the websocket messages the page sends meanwhile, against the explorer's own (server-side)
time cursor measured in the same run.

    python benchmarks/element.py [--moves 60] [--play-s 4] [--query '?models=...']

Starts the explorer as the README does (python -m app.serve), opens it in Debian's
/usr/bin/chromium with all five models shown, and:
  (1) baseline: sets the explorer tab's time cursor (the Player, a server round trip) to
      new positions back to back, timing each from the set to the first animation frame
      after the θ_T–θ_D cursor markers have new data;
  (2) the element tab: sets its cursor to new frames back to back, timing each from the set
      to the next animation frame (the element's sources are written synchronously in the
      page, and Bokeh paints in that frame);
  (3) presses ▶ for --play-s seconds and counts the distinct frames painted per second;
  (4) counts the websocket frames the page sent during (2) and (3);
  (5) with --gif: a second session's φ changes (slider -> new data repainted, as
      benchmarks/latency.py) alone, then while the first session's "Make GIF" renders.
Targets (issue 14): repaint p50 <= 20 ms, play >= 30 frames/s, 0 messages while the cursor
moves. Never run by the test suite.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from latency import ARGS, CHROMIUM, DRIVE, start_explorer, stats  # noqa: E402

ALL = "?models=double-shearing,revised-double-shearing,cosserat,coaxial,free-rotating"

READY = ("() => window.Bokeh && Bokeh.documents.length && "
         "Bokeh.documents[0].get_model_by_name('theta-double-shearing') && "
         "Bokeh.documents[0].get_model_by_name('theta-double-shearing').data.ys.length > 0")
FRAMES_READY = ("() => { const m = Bokeh.documents[0].get_model_by_name('element-frames');"
                " return !!m && m.data.v.length > 0; }")

# the explorer's Player: find it, set it, wait for the cursor markers' new data + a frame
PLAYER = """async (values) => {
  const doc = Bokeh.documents[0];
  const player = [...doc.all_models].find((m) => m.type === 'Player' || (m.constructor && m.constructor.__name__ === 'Player'))
      || [...doc.all_models].find((m) => 'loop_policy' in m.properties);
  const src = doc.get_model_by_name('theta-cursor');
  const out = [];
  for (const v of values) {
    out.push(await new Promise((resolve) => {
      const t0 = performance.now();
      const slot = () => { src.properties.data.change.disconnect(slot);
                           requestAnimationFrame(() => resolve(performance.now() - t0)); };
      src.properties.data.change.connect(slot);
      player.value = v;
      setTimeout(() => { src.properties.data.change.disconnect(slot); resolve(NaN); }, 10000);
    }));
  }
  return out;
}"""

ELEMENT = """async (values) => {
  const s = Bokeh.documents[0].get_model_by_name('element-cursor');
  const sq = Bokeh.documents[0].get_model_by_name('element-square');
  const out = [];
  for (const v of values) {
    out.push(await new Promise((resolve) => {
      const t0 = performance.now();
      const before = sq.data.x;
      s.value = v;
      requestAnimationFrame(() => resolve(sq.data.x !== before ? performance.now() - t0 : NaN));
    }));
  }
  return out;
}"""

PLAY = """async (ms) => {
  const doc = Bokeh.documents[0];
  const s = doc.get_model_by_name('element-cursor');
  const play = doc.get_model_by_name('element-play');
  const seen = [];
  let frames = 0, last = s.value;
  const count = () => { if (s.value !== last) { frames++; last = s.value; seen.push(s.value); } };
  const t0 = performance.now();
  play.active = true;
  await new Promise((resolve) => {
    const tick = () => { count(); if (performance.now() - t0 < ms) requestAnimationFrame(tick); else resolve(); };
    requestAnimationFrame(tick);
  });
  play.active = false;
  return [frames, performance.now() - t0, seen.length];
}"""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--moves", type=int, default=60, help="cursor moves measured (default 60)")
    ap.add_argument("--play-s", type=float, default=4.0, help="seconds of play (default 4)")
    ap.add_argument("--query", default=ALL, help="explorer link query (default: all five models)")
    ap.add_argument("--gif", action="store_true", help="also measure another session while a GIF renders")
    args = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    values = [(7 * k + 3) % 201 for k in range(args.moves + 5)]
    proc, url = start_explorer()
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
            page = browser.new_page(viewport={"width": 1500, "height": 1100})
            sent = []
            page.on("websocket", lambda ws: ws.on("framesent", lambda p: sent.append(p)))
            page.goto(url + args.query)
            page.wait_for_function(READY, timeout=60000)
            page.wait_for_timeout(1000)
            base = page.evaluate(PLAYER, values)[5:]
            page.get_by_text("Element", exact=True).first.click()
            page.wait_for_function(FRAMES_READY, timeout=60000)
            page.wait_for_timeout(1000)
            n0 = len(sent)
            moves = page.evaluate(ELEMENT, values)[5:]
            frames, ms, _ = page.evaluate(PLAY, args.play_s * 1000.0)
            page.wait_for_timeout(500)
            n_sent = len(sent) - n0
            gif = None
            if args.gif:
                gif = measure_gif(browser, page, url)
            browser.close()
    finally:
        proc.terminate()
        proc.wait(10)
    b50, b95 = stats(base)
    e50, e95 = stats(moves)
    fps = frames / (ms / 1000.0)
    print(f"time cursor -> repaint, {args.moves} moves, ms (all five models shown)")
    print(f"  baseline: explorer tab's cursor (server round trip)  p50 {b50:7.1f}   p95 {b95:7.1f}")
    print(f"  element tab's cursor (in the browser)                p50 {e50:7.1f}   p95 {e95:7.1f}"
          f"   ({sum(1 for x in moves if x != x)} not repainted)")
    print(f"  element p50 / baseline p50 = {e50 / b50:.3f}   (target: p50 <= 20 ms)")
    print(f"  play: {frames} frames in {ms / 1000:.2f} s = {fps:.1f} frames/s   (target >= 30)")
    print(f"  websocket messages sent by the page while the element cursor moved and played: {n_sent}"
          "   (target 0)")
    if gif is not None:
        alone, during, gif_s = gif
        a50, a95 = stats(alone)
        d50, d95 = stats(during)
        print(f"another session's φ change -> repaint, ms: alone p50 {a50:.1f} p95 {a95:.1f};"
              f" while a GIF renders ({gif_s:.1f} s) p50 {d50:.1f} p95 {d95:.1f}"
              f"  (p50 ratio {d50 / a50:.2f}, {len(during)} changes)")
    return 0


DEEP_TEXT = """(el) => {
  const out = [];
  const walk = (n) => { if (n.shadowRoot) walk(n.shadowRoot);
    for (const c of n.childNodes) { if (c.nodeType === 3) out.push(c.textContent); else if (c.nodeType === 1) walk(c); } };
  walk(el);
  return out.join(' ');
}"""

WATCH = [[f"{plot}-{m}", "data"] for plot in ("theta", "i")
         for m in ("double-shearing", "revised-double-shearing")]


def measure_gif(browser, page, url):
    """Another session's phi changes alone, then while ``page`` makes its GIF."""
    import time

    other = browser.new_page(viewport={"width": 1500, "height": 1100})
    other.goto(url + "?models=double-shearing,revised-double-shearing")
    other.wait_for_function(READY, timeout=60000)
    other.wait_for_timeout(1000)
    slider = {"start": 0.5, "end": 90}
    values = [35.0 - 0.5 * (k + 1) for k in range(25)]
    alone = other.evaluate(DRIVE, [slider, WATCH, values])[5:]
    page.bring_to_front()
    page.locator(".rpam-gif-make button").first.click()
    t0 = time.monotonic()
    page.locator(".rpam-gif-progress").first.wait_for(state="visible", timeout=10000)
    during = []
    other.bring_to_front()
    k = 0
    while True:
        status = page.locator(".rpam-gif-status").first.evaluate(DEEP_TEXT)
        ready = "GIF ready" in status
        if (ready and k > 0) or time.monotonic() - t0 > 300:
            break
        vals = [20.0 + 0.5 * ((k + j) % 20) for j in range(5)]
        during += other.evaluate(DRIVE, [slider, WATCH, vals])
        k += 5
    gif_s = time.monotonic() - t0
    other.close()
    return alone, during, gif_s


if __name__ == "__main__":
    sys.exit(main())
