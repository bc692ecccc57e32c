"""Objects whose construction can pause: a class's ``_made(*args)`` is a generator that does
the work of its ``__init__`` and yields between the parts of it.

``Cls(*args)`` does it all at once; ``obj = yield from Cls.in_steps(*args)`` inside another
such generator does it a part at a time. A served session is built so (turns.py): while it
is, the event loop handles the changes of the sessions already open between two parts.
"""

from __future__ import annotations


class Steps:
    """Mixin: ``__init__`` runs ``_made`` to its end; :meth:`in_steps` pauses between its parts."""

    def __init__(self, *args, **kwargs):
        for _ in self._made(*args, **kwargs):
            pass

    @classmethod
    def in_steps(cls, *args, **kwargs):
        """A generator that makes ``cls(*args, **kwargs)`` a part per ``next`` and returns it."""
        self = cls.__new__(cls)
        yield from self._made(*args, **kwargs)
        return self

    def _made(self, *args, **kwargs):  # pragma: no cover - each class has its own
        raise NotImplementedError
        yield
