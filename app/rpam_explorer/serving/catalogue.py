"""The exercises this server knows: rpam's own and, where the teacher names a file of their
own, those of the file (``RPAM_EXERCISES_FILE``: TOML as ``rpam exercises --file`` reads it,
rpam.load_exercises), so that the links on the sheets made from that file open their
exercise in the explorer (views/exercise.py) and the teacher's page (teacher.py) checks
their answers.

The file is read once per process, when the server starts (:func:`settings`, called by
serving.main: a bad file stops the start with one line and exit status 2) and kept
read-only; after editing it, start the server again. Nothing here is mutable or per session.
"""

from __future__ import annotations

import functools
import os

import rpam

#: The environment variable naming the teacher's file of exercises.
FILE = "RPAM_EXERCISES_FILE"


class CatalogueConfigError(ValueError):
    """A file of exercises that cannot be served: one line naming it and what is wrong."""


def settings(environ=None):
    """Read and check the teacher's file, if one is named. Raises CatalogueConfigError."""
    exercises(environ)


def exercises(environ=None):
    """rpam's exercises and the teacher's, in that order: a read-only mapping of name ->
    rpam.Exercise (rpam.EXERCISES when no file is named)."""
    path = (os.environ if environ is None else environ).get(FILE, "").strip()
    return _with_file(os.path.abspath(path)) if path else rpam.EXERCISES


def get(name, environ=None):
    """One exercise by name, of :func:`exercises` (rpam.get_exercise: a ParameterError
    listing those that exist)."""
    return rpam.get_exercise(name, exercises(environ))


def names(environ=None):
    """The names of the exercises this server knows, comma-separated."""
    return ", ".join(exercises(environ))


@functools.lru_cache(maxsize=4)
def _with_file(path):
    try:
        return rpam.load_exercises(path, beside=rpam.EXERCISES)
    except rpam.ExerciseError as exc:
        why = str(exc)
        why = why[len(path) + 1:].strip() if why.startswith(path + ":") else why  # the path once
        raise CatalogueConfigError(f"{FILE} = {path!r}: {why}") from None
