"""Bokeh's and Panel's functions that import a name each time they are called, with the
name imported once.

A ``from ..x import Y`` inside a function body runs Python's import machinery on every
call (the module is found in ``sys.modules``, but resolving the relative name reads its
package's spec each time): about 2.9 µs here. Four functions that making, setting and
serialising models call thousands of times per session do it; with the names imported
once, a session's build took 119.3 against 131.4 ms in-process (alternating, medians of 20):

- Bokeh's ``Property.prepare_value`` (every value set on a model: ~1 300 calls a session)
  imports ``HasProps``;
- Bokeh's ``make_id`` (every model made: ~350) imports ``ID``;
- Bokeh's ``is_DataModel`` (every model class, each time a document is serialised: ~550)
  imports ``DataModel``;
- Panel's ``config.__getattribute__`` (every read of a Panel setting: ~850, 6.5 µs each)
  imports ``state``.

The first two are made anew from their own source (:func:`hoisted`), with each such
import line replaced by the name imported once; nothing else of their code changes. The
third is answered once per class (whether a class is a data model is fixed when the class
is made). The fourth is Panel's method with the import at the top (:func:`_config_getattribute`,
its code otherwise Panel's, line for line). tests/app/patches/test_hoisted.py checks that each gives what
the library's own gives (values, conversions, errors, ids, settings read with and without a
session) and that a session's document is the same with them and without.
"""

from __future__ import annotations

import __future__
import copy
import importlib
import inspect
import re
import sys
import textwrap

_MARK = "_rpam_hoisted"
_IMPORT = re.compile(r"^(\s*)from (\.+)([\w.]*) import (\w+)\s*$")
_installed = {}


def hoisted(func):
    """``func`` (a plain function, no closure, no decorator) made anew from its source, in
    its module's globals, with each ``from .x import Y`` line of its body replaced by
    ``Y = <Y, imported now>``; the same line numbers. Refuses what it cannot make so."""
    if func.__code__.co_freevars:
        raise ValueError(f"{func.__qualname__} has a closure")
    lines, first = inspect.getsourcelines(func)
    module = sys.modules[func.__module__]
    out, done = [], 0
    for line in lines:
        m = _IMPORT.match(line)
        if m:
            indent, dots, rel, name = m.groups()
            key = f"_rpam_hoisted_{name}"
            value = getattr(importlib.import_module(dots + rel, module.__package__), name)
            if module.__dict__.setdefault(key, value) is not value:
                raise ValueError(f"{module.__name__}.{key} is taken")
            line, done = f"{indent}{name} = {key}\n", done + 1
        out.append(line)
    src = textwrap.dedent("".join(out))
    if not done or not src.startswith("def "):
        raise ValueError(f"{func.__qualname__}: no import to hoist, or not a plain function")
    # the module's __future__ features (annotations left unevaluated, as there)
    flags = 0
    for feature in __future__.all_feature_names:
        flag = getattr(__future__, feature).compiler_flag
        if func.__code__.co_flags & flag:
            flags |= flag
    ns = {}
    code = compile("\n" * (first - 1) + src, inspect.getsourcefile(func), "exec", flags=flags, dont_inherit=True)
    exec(code, module.__dict__, ns)
    new = ns[func.__name__]
    new.__qualname__, new.__doc__, new.__wrapped__ = func.__qualname__, func.__doc__, func
    new.__kwdefaults__, new.__defaults__ = func.__kwdefaults__, func.__defaults__
    setattr(new, _MARK, True)
    return new


def _config_getattribute(self, attr):
    """Panel's ``_config.__getattribute__`` (panel/config.py), with ``state`` imported once."""
    if config_module._config_uninitialized or attr in ('_param__private', '_globals', '_parameter_set', '__class__', 'param'):
        return super(_config, self).__getattribute__(attr)

    session_config = super(_config, self).__getattribute__('_session_config')
    curdoc = state.curdoc
    if curdoc and curdoc not in session_config:
        session_config[curdoc] = {}
    if (attr in ('raw_css', 'global_css', 'css_files', 'js_files', 'js_modules') and
        curdoc and attr not in session_config[curdoc]):
        new_obj = copy.copy(super(_config, self).__getattribute__(attr))
        setattr(self, attr, new_obj)
    if attr in _config._globals or attr == 'theme':
        return super(_config, self).__getattribute__(attr)
    elif curdoc and curdoc in session_config and attr in session_config[curdoc]:
        return session_config[curdoc][attr]
    elif f'_{attr}' in _config._parameter_set and getattr(self, f'_{attr}_') is not None:
        return super(_config, self).__getattribute__(f'_{attr}_')
    return super(_config, self).__getattribute__(attr)


config_module = _config = state = None


def hoist_imports():
    """Install the four (idempotent); returns True once they are in place."""
    global config_module, _config, state
    if _installed:
        return True
    from bokeh.core import has_props
    from bokeh.core.property.bases import Property
    from bokeh.util import serialization
    from panel.io.state import state as panel_state

    from . import unvalidated

    # prepare_value: under unvalidated's wrapper, if that is in place already
    current = Property.prepare_value
    wrapped = getattr(current, unvalidated._MARK, False)
    base = current.__wrapped__ if wrapped else current
    _installed["prepare_value"] = (Property, "prepare_value", current)
    Property.prepare_value = hoisted(base)
    if wrapped:
        unvalidated.keep_conversions()
    # make_id, wherever it was imported by name
    make_id = serialization.make_id
    fast = hoisted(make_id)
    for mod in list(sys.modules.values()):
        if getattr(mod, "make_id", None) is make_id:
            _installed.setdefault("make_id", []).append((mod, make_id))
            mod.make_id = fast
    # is_DataModel, once per class
    is_data_model = has_props.is_DataModel
    answers = {}

    def is_DataModel(cls):
        answer = answers.get(cls)
        if answer is None:
            answer = answers[cls] = is_data_model(cls)
        return answer

    is_DataModel.__wrapped__, is_DataModel.__doc__ = is_data_model, is_data_model.__doc__
    for mod in list(sys.modules.values()):
        if getattr(mod, "is_DataModel", None) is is_data_model:
            _installed.setdefault("is_DataModel", []).append((mod, is_data_model))
            mod.is_DataModel = is_DataModel
    # Panel's settings
    panel_config = importlib.import_module("panel.config")  # the module (panel.config is its instance)
    config_module, _config, state = panel_config, panel_config._config, panel_state
    _installed["config"] = (_config, "__getattribute__", _config.__getattribute__)
    _config.__getattribute__ = _config_getattribute
    return True


def uninstall():
    """The libraries' own functions back (for the tests that compare them)."""
    from bokeh.core.property.bases import Property

    from . import unvalidated

    if not _installed:
        return
    for key in ("make_id", "is_DataModel"):
        for mod, original in _installed.pop(key, ()):
            setattr(mod, original.__name__, original)
    cls, name, original = _installed.pop("config")
    setattr(cls, name, original)
    cls, name, original = _installed.pop("prepare_value")
    wrapped = getattr(Property.prepare_value, unvalidated._MARK, False)
    Property.prepare_value = original
    if wrapped and not getattr(original, unvalidated._MARK, False):
        unvalidated.keep_conversions()
