"""Each Panel/Bokeh patch's share of a served session's CPU: the class opening at once with
that patch alone turned off, alternating with every patch on.

    python benchmarks/patch_share.py [--patches NAME ...] [--rounds 2] [--sessions 40]

For each round and each patch (default: every patch of ``rpam_explorer.patches.PATCHES``
active on the installed versions), two servers are started one after the other as
``benchmarks/opening.py`` starts one (``python -m app.serve``): one with every patch on
(``RPAM_PATCHES=auto``) and one with ``RPAM_PATCHES_SKIP=NAME``; the order alternates from
round to round. Each is warmed with two sessions, then ``--sessions`` protocol clients
(benchmarks/wsclient.py: GET, websocket, document pulled) open at the same moment, and the
server's CPU time over the opening divided by their number is its CPU per session. The
same run also measures stock mode (``RPAM_PATCHES=off``) against all on.

Prints, per patch: the CPU per session with all on and with it off (each round), and its
share, (off - on) / on, as the median over the rounds with the range; a share of at least
3 % keeps a patch that only buys speed (issue 31). Traffic to 127.0.0.1 only; every wait is
bounded. The machine's speed moves: only the alternating pairs compare.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


sys.path.insert(0, str(ROOT / "benchmarks"))
import opening  # noqa: E402  (benchmarks/opening.py: its server start, clients and CPU readings)

load = opening.load


def per_session(env, n, tmp):
    """Server CPU seconds per session for n sessions opened at once, on a server started
    with ``env`` added to this process's environment; (per session, errors)."""
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        log_path = Path(tmp) / "server.log"
        proc, url = load.start_explorer(1, log_path)
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    try:
        async def measure():
            opening.AsyncHTTPClient.configure(None, max_clients=1000)
            errors: list[str] = []
            warm, _ = await opening.open_many(url, 2, errors)
            await opening.close_all(warm)
            c0 = load.cpu_s(proc.pid)
            sessions, _times = await opening.open_many(url, n, errors)
            per = (load.cpu_s(proc.pid) - c0) / n
            await opening.close_all(sessions)
            return per, errors

        per, errors = asyncio.run(measure())
        errors += load.server_errors(log_path.read_text(errors="replace").splitlines())
        return per, errors
    finally:
        load.stop_explorer(proc)


def active_patches():
    sys.path.insert(0, str(ROOT / "app"))
    from rpam_explorer import patches

    pair = patches.versions()
    return [p.name for p in patches.PATCHES if pair in p.checked_on]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--patches", nargs="+", help="the patches to measure (default: every active one)")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--sessions", type=int, default=40)
    args = ap.parse_args(argv)
    names = args.patches or active_patches()
    configs = [("stock (RPAM_PATCHES=off)", {"RPAM_PATCHES": "off"})] + [
        (name, {"RPAM_PATCHES_SKIP": name}) for name in names]
    results = {label: [] for label, _ in configs}
    errors = 0
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            for label, env in configs:
                pair = [("on", {"RPAM_PATCHES": "auto"}), ("off", env)]
                if r % 2:
                    pair.reverse()
                got = {}
                for which, e in pair:
                    per, errs = per_session(e, args.sessions, tmp)
                    errors += len(errs)
                    got[which] = per
                    for line in errs[:3]:
                        print(f"  error ({label}, {which}): {line[:300]}", flush=True)
                results[label].append((got["on"], got["off"]))
                print(f"round {r + 1}  {label:28s} all on {got['on']:.3f} s  off {got['off']:.3f} s  "
                      f"share {(got['off'] - got['on']) / got['on']:+.1%}", flush=True)
    print(f"\nN = {args.sessions} at once, {args.rounds} alternating rounds, server CPU per session; "
          f"{errors} errors")
    print(f"{'patch':28s} {'all on [s]':>18s} {'this off [s]':>18s} {'share (median, range)':>28s}")
    for label, pairs in results.items():
        shares = [(off - on) / on for on, off in pairs]
        ons = ", ".join(f"{on:.3f}" for on, _ in pairs)
        offs = ", ".join(f"{off:.3f}" for _, off in pairs)
        print(f"{label:28s} {ons:>18s} {offs:>18s} {statistics.median(shares):+10.1%} "
              f"({min(shares):+.1%} .. {max(shares):+.1%})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
