"""Panel's synced parameters worked out once per model made, not once per parameter.

Panel's ``Syncable._init_params`` (the values a Panel object hands to the Bokeh model it
makes for a document) asks, for each of the object's parameters, whether it is in
``self._synced_params``: a property that builds the list of the object's synced parameters
anew on each read. For a widget of about 30 parameters that is about 30 such lists of 30
names for every model made, and a session makes about 70 (5.7 % of building and
serialising a session in-process: 202.5 against 190.9 ms, medians of 21, alternating).
Here the list is read once per call, as a set: the property reads the class's parameters
and its ``_manual_params``, which a call does not change, so the values and their order are
Panel's. Only Panel's own method is replaced (a class that overrides it keeps its own), and
a test compares the values with Panel's for every Panel class that uses it.
"""

from __future__ import annotations


def synced_params_once():
    """Install it (idempotent). Returns True once it is in place."""
    from panel.reactive import Syncable

    if getattr(Syncable._init_params, "_rpam_once", False):
        return True
    original = Syncable._init_params

    def _init_params(self):  # Panel's, with the synced parameters read once
        synced = set(self._synced_params)
        params = {}
        for p in self.param:
            if p not in synced:
                continue
            v = getattr(self, p)
            if v is not None:
                params[p] = v
        return params

    _init_params._rpam_once = True
    _init_params._rpam_original = original
    Syncable._init_params = _init_params
    return True


def uninstall():
    """Panel's own method back (for the test that compares them)."""
    from panel.reactive import Syncable

    original = getattr(Syncable._init_params, "_rpam_original", None)
    if original is not None:
        Syncable._init_params = original
