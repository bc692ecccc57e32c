"""``rpam reproduce ITEM --out DIR``: the paper's Table 1 and Figs 1-6 as CSV and PNG."""

from __future__ import annotations

import sys
import time


def add_parser(sub):
    from .._teaching.reproduce import ITEMS

    p = sub.add_parser(
        "reproduce",
        help="regenerate the paper's Table 1 and Figs 1-6 as CSV and PNG",
        description="Regenerate a table or figure of Jiang & Harris (section 4) as CSV (the solver's "
        "format) and PNG (matplotlib, no display). 'all' writes every item; Table 1 is also printed. "
        "See REPRODUCTION.md for each item against the paper.",
    )
    p.add_argument("item", choices=list(ITEMS) + ["all"], metavar="ITEM",
                   help="one of: " + ", ".join(list(ITEMS) + ["all"]))
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    p.add_argument("--dpi", type=int, default=100, help="PNG resolution [dots per inch] (default: 100)")
    p.set_defaults(run=run)


def run(args):
    from .._teaching.reproduce import ITEMS, format_table1, reproduce

    items = list(ITEMS) if args.item == "all" else [args.item]
    t0 = time.perf_counter()
    for name in items:
        t = time.perf_counter()
        out = reproduce(name, args.out, dpi=args.dpi)
        if name == "table1":
            sys.stdout.write(format_table1(out["table"]) + "\n")
        files = ", ".join(str(p) for p in out["files"])
        sys.stdout.write(f"{name}: {files} ({time.perf_counter() - t:.2f} s)\n")
        sys.stdout.flush()
    if len(items) > 1:
        sys.stdout.write(f"all: {len(items)} items in {time.perf_counter() - t0:.2f} s\n")
    return 0
