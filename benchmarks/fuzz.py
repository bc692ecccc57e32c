"""The fuzz hunt: the test suite's fuzz properties with random seeds, for as long as asked.

    python benchmarks/fuzz.py --minutes 20            # random seeds on every core
    python benchmarks/fuzz.py --seed 912758730        # replay one seed, as the suite runs it

The test suite runs the same properties (tests/_fuzz.py: solve, solve_batch with its CSV
round trip, the CLI) with one fixed seed, so that CI is deterministic; finding new failures
is this script's job. Run it before resolving any issue that changes validation, the
solver or the CLI. Each seed runs all three properties at ``--scale`` times the suite's
numbers of cases (2000, 500, 700). A seed replays exactly (the same cases in any
process: tests/_fuzz.py pins Hypothesis's constant pool), here with ``--seed`` or in the
suite with ``RPAM_FUZZ_SEED=<seed> python -m pytest tests/rpam/test_fuzz.py``.

Prints one line per seed (its counts of returned and refused cases, its time, and ok or
the failure with Hypothesis's falsifying example), then the totals. Exits 1 if any seed
failed. Not run by the tests.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import random
import sys
import time
import traceback
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def run_seed(seed, scale):
    """All three properties at one seed: (seed, counts, seconds, failures)."""
    from tests import _fuzz

    counts: dict[str, int] = {}

    def count(key):
        counts[key] = counts.get(key, 0) + 1

    failures = []
    t0 = time.perf_counter()
    for name, test in _fuzz.hypothesis_tests(seed, scale, count).items():
        try:
            test()
        except Exception as exc:  # a property failed: keep the falsifying example
            text = "".join(traceback.format_exception_only(type(exc), exc)).strip()
            notes = "\n".join(getattr(exc, "__notes__", []))
            failures.append((name, f"{text}\n{notes}".strip()))
    return seed, counts, time.perf_counter() - t0, failures


def fmt_counts(counts):
    out = []
    for prop in ("solve", "batch", "cli"):
        ret, ref = counts.get(f"{prop} returned", 0), counts.get(f"{prop} refused", 0)
        out.append(f"{prop} {ret} returned / {ref} refused")
    return ", ".join(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, default=5.0, help="how long to hunt (default: 5)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                    help="processes, one seed each at a time (default: the cores)")
    ap.add_argument("--scale", type=float, default=1.0,
                    help="cases per seed relative to the suite's (default: 1)")
    ap.add_argument("--seed", type=int, action="append",
                    help="replay this seed (repeatable) instead of drawing random ones")
    args = ap.parse_args(argv)

    t_start = time.perf_counter()
    deadline = t_start + 60.0 * args.minutes
    rng = random.SystemRandom()
    results = []

    def report(res):
        seed, counts, secs, failures = res
        results.append(res)
        verdict = "ok" if not failures else "FAILED " + ", ".join(n for n, _ in failures)
        print(f"seed {seed}: {fmt_counts(counts)}; {secs:.0f} s; {verdict}", flush=True)
        for name, text in failures:
            print(f"  {name}: " + text.replace("\n", "\n    "), flush=True)

    if args.seed:
        for s in args.seed:
            report(run_seed(s, args.scale))
    else:
        ctx = mp.get_context("spawn")
        with ctx.Pool(args.workers, maxtasksperchild=1) as pool:
            pending = []
            while True:
                # keep one seed per worker in flight; no new seed once the time is up
                pending = [p for p in pending if not p.ready()]
                if time.perf_counter() < deadline and len(pending) < args.workers:
                    pending.append(pool.apply_async(run_seed, (rng.randrange(2**32), args.scale),
                                                    callback=report))
                    continue
                if not pending and time.perf_counter() >= deadline:
                    break
                time.sleep(0.2)

    total: dict[str, int] = {}
    for _, counts, _, _ in results:
        for k, v in counts.items():
            total[k] = total.get(k, 0) + v
    failed = [r for r in results if r[3]]
    cases = sum(total.values())
    print(f"fuzz: {len(results)} seeds, {cases} cases in {time.perf_counter() - t_start:.0f} s "
          f"({args.workers if not args.seed else 1} workers): {fmt_counts(total)}")
    print(f"fuzz: {len(failed)} seeds failed" + (": " + ", ".join(str(r[0]) for r in failed) if failed else ""))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
