"""Bokeh's property validation off while a session is built in steps, as Panel's
``config.disable_validation`` turns it off for a whole process ("speeding up applications"),
but only for the steps of a build, and with Bokeh's conversions kept.

Every value set on a Bokeh model is checked against its property's type first (a few
thousand values per session, about 10 000 checks: Either, List, Enum, ...). What a session's
build sets is the explorer's own code and Panel's, the same values for every session (the
settings of a link are checked by query.read, the parameters' bounds and rpam before any
widget sees them). With the checks off, building and serialising a session in-process took
196.1 against 204.9 ms (medians of 15, alternating; benchmarks in docs/deployment.md).

Bokeh's check does one more thing: a value its type refuses is converted when the property
``accepts`` it in another form (a figure's title given as a string becomes a ``Title``).
So a property with such alternatives is still checked (and converted) here; every other
property takes its value as given. A test builds a session both ways and compares the
documents' JSON model for model, and another checks that the checks are back on after each
step (a step that fails included), so that the changes of the sessions already open, which
run between the steps, are checked as always.
"""

from __future__ import annotations

import contextlib

_MARK = "_rpam_keeps_conversions"


def keep_conversions():
    """Make Bokeh's ``Property.prepare_value`` check (and so convert) a value for a property
    with alternatives even while validation is off. Idempotent; returns True once in place.
    With validation on it is Bokeh's method, unchanged."""
    from bokeh.core.property import bases

    Property = bases.Property
    if getattr(Property.prepare_value, _MARK, False):
        return True
    original = Property.prepare_value

    def prepare_value(self, owner, name, value, *, hint=None):
        if self.alternatives and not Property._should_validate:
            Property._should_validate = True
            try:
                return original(self, owner, name, value, hint=hint)
            finally:
                Property._should_validate = False
        return original(self, owner, name, value, hint=hint)

    setattr(prepare_value, _MARK, True)
    prepare_value.__wrapped__ = original
    prepare_value.__doc__ = original.__doc__
    Property.prepare_value = prepare_value
    return True


@contextlib.contextmanager
def unvalidated():
    """Bokeh's property validation off for the block (what it was is restored after, also
    when the block fails); properties with alternatives are still checked (keep_conversions)."""
    from bokeh.core.property.bases import Property

    keep_conversions()
    old = Property._should_validate
    Property._should_validate = False
    try:
        yield
    finally:
        Property._should_validate = old


def steps_unvalidated(steps):
    """The generator ``steps`` (one part of a build per ``next``) with each part run under
    :func:`unvalidated`, and validation as it was between two parts; ``steps`` itself where
    the patch is not in use (patches.active("unvalidated"))."""
    from . import active

    if not active("unvalidated"):
        return steps
    return _unvalidated_steps(steps)


def _unvalidated_steps(steps):
    try:
        while True:
            with unvalidated():
                try:
                    next(steps)
                except StopIteration:
                    return
            yield
    finally:
        steps.close()
