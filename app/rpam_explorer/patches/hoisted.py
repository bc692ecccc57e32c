"""Two of Bokeh's and Panel's functions that import a name each time they are called,
answered without that import.

A ``from ..x import Y`` inside a function body runs Python's import machinery on every
call (the module is found in ``sys.modules``, but resolving the relative name reads its
package's spec each time): about 2.9 µs here. Two functions that serialising a document and
reading Panel's settings call hundreds of times per session do it:

- Bokeh's ``is_DataModel`` (every model class, each time a document is serialised: ~550)
  imports ``DataModel``: it is answered once per class (whether a class is a data model is
  fixed when the class is made), by a wrapper that calls Bokeh's own function the first time,
  put where Bokeh's modules hold it (``bokeh.core.has_props``, ``bokeh.document.document``);
- Panel's ``config.__getattribute__`` (every read of a Panel setting: ~850, 6.5 µs each)
  imports ``state``: :func:`_config_getattribute` is Panel's method with the import at the
  top, its code otherwise Panel's, line for line.

No library source is rewritten or executed here. (Bokeh's ``Property.prepare_value`` and
``make_id`` import a name per call too; they were made anew from their source text with the
import replaced, which was dropped: a wrapper cannot take an import out of a function's body.)
tests/app/patches/test_hoisted.py checks that each gives what the library's own gives (values,
errors, settings read with and without a session) and that a session's document is the same
with them and without.
"""

from __future__ import annotations

import copy
import importlib

_installed = {}
#: The modules whose ``is_DataModel`` is Bokeh's function (imported there by name).
DATA_MODEL_HOLDERS = ("bokeh.core.has_props", "bokeh.document.document")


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
    """Install the two (idempotent); returns True once they are in place. Marked installed
    only once both are in place."""
    global config_module, _config, state
    if _installed:
        return True
    from bokeh.core import has_props
    from panel.io.state import state as panel_state

    done = {}
    # is_DataModel, once per class, where Bokeh's modules hold it
    is_data_model = has_props.is_DataModel
    answers = {}

    def is_DataModel(cls):
        answer = answers.get(cls)
        if answer is None:
            answer = answers[cls] = is_data_model(cls)
        return answer

    is_DataModel.__wrapped__, is_DataModel.__doc__ = is_data_model, is_data_model.__doc__
    for name in DATA_MODEL_HOLDERS:
        mod = importlib.import_module(name)
        if getattr(mod, "is_DataModel", None) is is_data_model:
            done.setdefault("is_DataModel", []).append((mod, is_data_model))
            mod.is_DataModel = is_DataModel
    # Panel's settings
    panel_config = importlib.import_module("panel.config")  # the module (panel.config is its instance)
    config_module, _config, state = panel_config, panel_config._config, panel_state
    done["config"] = (_config, "__getattribute__", _config.__getattribute__)
    _config.__getattribute__ = _config_getattribute
    _installed.update(done)
    return True


def uninstall():
    """The libraries' own functions back (for the tests that compare them)."""
    if not _installed:
        return
    for mod, original in _installed.pop("is_DataModel", ()):
        setattr(mod, original.__name__, original)
    cls, name, original = _installed.pop("config")
    setattr(cls, name, original)
    _installed.clear()
