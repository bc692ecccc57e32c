"""``rpam exercises NAME --roster roster.csv --out DIR``: a teacher's printable sheets and answer key.

One HTML page per student of the roster (their variant of the question, their link to the
explorer ``BASE/?exercise=NAME&student=ID`` as text and as a QR code drawn inline, so the page
needs no network), one page with all of them (a page break between students), the answer key as
CSV, and each student's data file for an exercise with a record. ``NAME`` may be ``all``;
``--list`` prints the exercises. A bad roster, exercise file or base URL is one line, exit status
2, and nothing is written.
"""

from __future__ import annotations

import os
import shlex
import sys


def add_parser(sub):
    p = sub.add_parser(
        "exercises",
        help="print a class's exercise sheets (per-student variants, links, QR codes) and the answer key",
        description="Write one printable HTML page per student of the roster (their variant of the "
        "exercise, their explorer link BASE/?exercise=NAME&student=ID as text and as a QR code), "
        "all.html with every page, key.csv (exercise, student_id, the varied quantities, answer, "
        "unit, tolerance) and, for an exercise with a data file, records/NAME-ID.csv. The roster is "
        "a CSV whose header has student_id (ids of ASCII letters, digits, '.', '_', '-', at most 64; "
        "a name column is printed too). NAME 'all' puts every exercise on each student's page.",
    )
    p.add_argument("name", nargs="?", metavar="NAME", help="an exercise (see --list) or 'all'")
    p.add_argument("--roster", metavar="CSV", help="the class: a CSV with a student_id column")
    p.add_argument("--out", metavar="DIR", help="output folder (created if missing)")
    p.add_argument("--base-url", default="http://localhost:5006/", metavar="URL",
                   help="the explorer's address the links point at (default: http://localhost:5006/)")
    p.add_argument("--file", metavar="TOML", help="a TOML file of your own exercises, added to rpam's")
    p.add_argument("--list", action="store_true", help="list the exercises and exit")
    p.set_defaults(run=run)


def _fail(message):
    sys.stderr.write(f"rpam: error: {message}\n")
    return 2


def run(args):
    from .._solving.validate import ParameterError
    from .._teaching.exercises import EXERCISES, ExerciseError, load_exercises, write_sheets

    exercises = EXERCISES
    if args.file:
        try:
            exercises = load_exercises(args.file, beside=EXERCISES)
        except ExerciseError as exc:
            return _fail(str(exc))
    if args.list:
        for name, ex in exercises.items():
            sys.stdout.write(f"{name}: {ex.title}\n")
        return 0
    if args.name is None:
        return _fail("NAME is required: an exercise (" + ", ".join(exercises) + ") or all")
    for opt in ("roster", "out"):
        if getattr(args, opt) is None:
            return _fail(f"--{opt} is required")
    if args.name == "all":
        chosen = list(exercises.values())
    elif args.name in exercises:
        chosen = [exercises[args.name]]
    else:
        raise ParameterError("exercise", args.name, "one of " + ", ".join(exercises) + ", all")
    try:
        files = write_sheets(chosen, args.roster, args.out, base_url=args.base_url)
    except ExerciseError as exc:
        return _fail(str(exc))
    pages = sum(1 for f in files if f.endswith(".html")) - 1
    sys.stdout.write(f"{', '.join(ex.name for ex in chosen)}: {pages} student pages, all.html and "
                     f"key.csv in {args.out}\n")
    if args.file and any(ex.name not in EXERCISES for ex in chosen):
        # the links open the teacher's exercises only where the explorer serves the same file
        path = os.path.abspath(args.file)
        sys.stdout.write(f"the links open your exercises in an explorer served with them: "
                         f"rpam explore --exercises {shlex.quote(path)} "
                         f"(or RPAM_EXERCISES_FILE={shlex.quote(path)})\n")
    return 0
