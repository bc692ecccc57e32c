"""A session's Bokeh figures copied from one set made per process, not made anew.

Making the three figures of the explorer tab (plots.Figures: about 200 Bokeh models) was
the largest single part of opening a session: 45-70 ms of its 200-250 ms in-process
(docs/deployment.md, Capacity). Bokeh makes each model through its property machinery:
every value set goes through its descriptor, is prepared, wrapped, and notified to the
model's owners, and every per-instance default is made; and every session makes exactly
the same models with the same values. Here the first session of a process makes them once
(the *template*, never put in a document nor handed to a session) and every session gets a
copy of it (:func:`copied`), made in about a tenth of the time: each model a new instance of
its class with a new id, no document and no callback, holding copies of the template's
property values (lists, dicts and Bokeh's containers copied, their owner the new model,
writable arrays copied (read-only ones, rpam's results, shared as sessions made afresh share
them), the models they reach copied once each, so that what is shared between them
in the template is shared between them in the copy); the Python object holding them a new
instance with its attributes copied the same way.

Sessions stay isolated: a copy shares no model and no mutable value with the template or
with another copy; what it shares is only immutable values (numbers, strings, None, tuples
of these, enumerations, Bokeh's singletons and read-only arrays). The template is refused if a model holds a
Python callback, belongs to a document, or a value is one this module does not know how to
copy (a callable, say): it must be made of property values only. tests/app/patches/test_copies.py checks
that a session's document is the same JSON with copies as with figures made afresh, that a
copy shares nothing mutable with the template, and that changing one changes neither the
template nor another copy.
"""

from __future__ import annotations

import dataclasses
import enum
import logging
from collections import defaultdict

import numpy as np
from bokeh.core.has_props import HasProps
from bokeh.core.property.singletons import Intrinsic, Undefined
from bokeh.core.property.wrappers import PropertyValueContainer
from bokeh.model import Model
from bokeh.util.dataclasses import Unspecified

from . import active

log = logging.getLogger(__name__)

#: False: every session makes its figures afresh (the tests compare both ways).
ENABLED = True
#: The templates of this process: {key: object}. Never handed to a session.
_TEMPLATES: dict = {}

#: Values shared as they are: immutable.
_SHARED_TYPES = (type(None), bool, int, float, complex, str, bytes)
#: What a model's instance dict holds besides property values (Bokeh 3.x's HasProps,
#: HasDocumentRef, the callback managers and figure's GlyphAPI).
_MODEL_STATE = frozenset({"_id", "_document", "_temp_document", "_callbacks", "_event_callbacks",
                          "_property_values", "_unstable_default_values", "_unstable_themed_values",
                          "_initialized"})


class NotCopyable(TypeError):
    """A template holds something this module does not copy."""


def copied(key, make, keep=None):
    """A copy (:func:`copy_models`) of the object ``make()`` returns, made once per process
    for ``key``; ``make()`` itself where the patch is not in use (patches.active("copies"),
    or :data:`ENABLED` false), and where the copy fails (the template is then dropped: the
    key's later sessions make theirs afresh too). ``keep``: an object kept alive with the
    template (one whose ``id`` is part of ``key``, so that the id cannot name another object
    while the template is kept)."""
    if not ENABLED or not active("copies"):
        return make()
    entry = _TEMPLATES.get(key)
    if entry is not None and entry[0] is None:  # its copy failed once: made afresh
        return make()
    made = make() if entry is None else None
    try:
        copy = copy_models(made if entry is None else entry[0])
    except Exception as exc:  # NotCopyable, or anything else a copy meets: the figures made
        log.warning("figures %r made afresh: their copy failed (%s: %s)", key, type(exc).__name__, exc)
        _TEMPLATES[key] = (None, None)
        return made if made is not None else make()  # a template never handed out is this session's
    if entry is None:
        _TEMPLATES[key] = (made, keep)
    return copy


def template(key):
    """The template kept for ``key`` (None if there is none yet; for tests)."""
    entry = _TEMPLATES.get(key)
    return None if entry is None else entry[0]


def copy_models(obj):
    """A copy of ``obj`` (a plain Python object whose attributes hold Bokeh models, their
    containers and plain values): see the module's docstring. Raises NotCopyable."""
    memo = {}
    new = object.__new__(type(obj))
    new.__dict__.update({k: _copy(v, memo) for k, v in vars(obj).items()})
    return new


def _copy(value, memo):
    t = type(value)
    if t in _SHARED_TYPES or value is Undefined or value is Intrinsic or value is Unspecified:
        return value
    if isinstance(value, np.generic):  # numpy's scalars
        return value
    key = id(value)
    if key in memo:
        return memo[key]
    if isinstance(value, Model):
        return _copy_model(value, memo)
    if isinstance(value, HasProps):
        raise NotCopyable(f"{value!r}: a HasProps that is not a Model")
    if isinstance(value, np.ndarray):
        if not value.flags.writeable:  # read-only (rpam's results): shared, as a session
            return value               # made afresh shares them
        new = value.copy()
    elif isinstance(value, dict):
        if t is defaultdict:
            new = defaultdict(value.default_factory,
                              ((_copy(k, memo), _copy(v, memo)) for k, v in value.items()))
        else:
            new = t((_copy(k, memo), _copy(v, memo)) for k, v in value.items())
    elif isinstance(value, (list, set, frozenset)):
        new = t(_copy(v, memo) for v in value)
    elif isinstance(value, tuple):
        items = [_copy(v, memo) for v in value]
        new = t(items) if t is tuple else t(*items)  # a named tuple
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        new = dataclasses.replace(value, **{f.name: _copy(getattr(value, f.name), memo)
                                            for f in dataclasses.fields(value) if f.init})
    elif isinstance(value, (enum.Enum, type, np.dtype)):
        return value
    else:
        raise NotCopyable(f"{value!r} ({t.__name__}): not a value this module copies")
    memo[key] = new
    return new


def _copy_model(model, memo):
    cls = type(model)
    if model.document is not None:
        raise NotCopyable(f"{model!r} belongs to a document")
    if model._callbacks or any(model._event_callbacks.values()):
        raise NotCopyable(f"{model!r} has Python callbacks")
    new = cls.__new__(cls)  # Bokeh's: a new id
    memo[id(model)] = new
    state = new.__dict__
    state.update(_document=None, _temp_document=None, _callbacks={}, _event_callbacks=defaultdict(list),
                 _unstable_themed_values={})
    if model._unstable_themed_values or model.__dict__.get("__themed_values__"):
        raise NotCopyable(f"{model!r} is themed")
    for name in ("_property_values", "_unstable_default_values"):
        values = {}
        for prop, value in getattr(model, name).items():
            c = _copy(value, memo)
            if isinstance(c, PropertyValueContainer):
                c._register_owner(new, cls.lookup(prop))
            values[prop] = c
        state[name] = values
    for attr, value in vars(model).items():  # a figure's GlyphAPI parent, for one
        if attr not in _MODEL_STATE:
            state[attr] = _copy(value, memo)
    state["_initialized"] = True
    return new
