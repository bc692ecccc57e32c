"""Panel's design modifiers of a component worked out once per (design, component class,
theme class), not once per component made.

Every Panel object made into a Bokeh model asks its design for its modifiers
(``Design._get_modifiers``: the parameter values and stylesheets the design gives that
class). Panel caches the class-hierarchy part (``_resolve_modifiers``, an lru_cache), but
then reads the theme's ``base_css`` and ``css`` on each call: ``param.Filename``
parameters, each read resolving its path on the file system through a
``ParameterizedFunction`` made for the read. A session asks about 97 times, for 17
distinct (design, class, theme) keys: in-process a session's build and serialisation took
208.2 against 228.5 ms with Panel's own (medians of 15, alternating).

Here the answer is kept per (design class, component class, theme class, isolated, served,
the theme's raw ``base_css`` and ``css``) when both of those are unset or files of Panel's
own themes (whose answer is a fixed URL); any other theme (a custom stylesheet, whose URL
may depend on the session) gets Panel's method. Each call hands out a new dict and a new
stylesheet list, as Panel's does (it shares the other values across calls too), so nothing
a session changes reaches another. A test compares the answers with Panel's for every
Panel component class and every design and theme Panel has.
"""

from __future__ import annotations

_MARK = "_rpam_once_per_class"


def _raw(theme, name):
    """The theme's value of ``name`` as set, not resolved (param 2's instance values, else
    the class's default)."""
    values = theme._param__private.values
    return values[name] if name in values else type(theme).param[name].default


def modifiers_once_per_class():
    """Install it (idempotent). Returns True once it is in place."""
    from panel.io.state import state
    from panel.theme.base import THEME_CSS, Design, Theme

    if getattr(Design._get_modifiers, _MARK, False):
        return True
    original = Design.__dict__["_get_modifiers"].__func__
    own = str(THEME_CSS)
    cache = {}

    def _get_modifiers(cls, viewable, theme=None, isolated=True):
        if not isinstance(theme, Theme):
            return original(cls, viewable, theme, isolated)
        css = (_raw(theme, "base_css"), _raw(theme, "css"))
        if any(c is not None and not str(c).startswith(own) for c in css):
            return original(cls, viewable, theme, isolated)  # a custom stylesheet
        is_server = bool(state.curdoc.session_context) if not state._is_pyodide and state.curdoc else False
        key = (cls, type(viewable), type(theme), isolated, is_server, css)
        hit = cache.get(key)
        if hit is None:
            hit = cache[key] = original(cls, viewable, theme, isolated)
        modifiers, child_modifiers = hit
        modifiers = dict(modifiers)
        if "stylesheets" in modifiers:
            modifiers["stylesheets"] = list(modifiers["stylesheets"])
        return modifiers, child_modifiers

    setattr(_get_modifiers, _MARK, True)
    _get_modifiers._rpam_original = original
    _get_modifiers._rpam_cache = cache
    Design._get_modifiers = classmethod(_get_modifiers)
    return True


def uninstall():
    """Panel's own method back (for the test that compares them)."""
    from panel.theme.base import Design

    original = getattr(Design._get_modifiers, "_rpam_original", None)
    if original is not None:
        Design._get_modifiers = classmethod(original)
