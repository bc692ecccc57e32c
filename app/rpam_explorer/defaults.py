"""Bokeh's immutable property defaults computed once per process, not once per access.

Bokeh works out a property's default each time an unset property is read
(``PropertyDescriptor._get_default``: the class's overridden defaults merged over its MRO,
the default copied, then validated and wrapped by ``prepare_value``). Every model made and
every model serialised reads every one of its properties, so a session of ~370 models did
this about 20 000 times on opening; it was the largest single cost of opening a session
(``themed_default`` 22 % of the server's time under py-spy, docs/deployment.md).

The result depends only on the property and the model's class, unless a theme overrides
the property for that instance or the default is made afresh for each instance (an
"unstable" default: a list, a dict, a new model). Here a default that is neither themed nor
unstable, and is an immutable value (None, a bool, a number, a string, or a tuple of these),
is remembered per (property, class) for the life of the process. What is shared between
sessions is therefore only immutable values Bokeh would have computed identically; mutable
defaults, themed values and every value a session sets go through Bokeh's own code as
before. tests/test_app.py checks that a document serialises to the same JSON with and
without it, and that no cached value is mutable.

Three lookups that making and reading models does are answered once as well, each with
Bokeh's result:
``HasProps.themed_values`` read ``getattr(self, "__themed_values__", None)``, which for the
many models no theme touches goes through ``HasProps.__getattr__`` and an AttributeError
(about 30 000 times per session): it now reads the instance's ``__dict__``, where
``apply_theme`` puts the value (anything else goes through Bokeh's own method);
``HasProps._overridden_defaults``, a class's overridden defaults merged over its MRO on
each call (about 4 000 times per session), is merged once per class and handed out
read-only (a ``MappingProxyType``; Bokeh's one caller only reads it); and
``PropertyDescriptor.has_unstable_default``, whether a property's default is made afresh
for each instance, which depends on the property and the class only (its default, and the
class's overrides) and was worked out for every property of every model made (about
12 000 times per session), is answered once per (property, class). Classes set their
overrides when they are made, before any instance reads them.
"""

from __future__ import annotations

_IMMUTABLE = (type(None), bool, int, float, str)
_MISSING = object()
_cache: dict = {}
_originals: dict = {}


def _immutable(value):
    if isinstance(value, _IMMUTABLE):
        return True
    return type(value) is tuple and all(_immutable(v) for v in value)


def cache_stable_defaults():
    """Install the cache (idempotent). Returns True once it is in place."""
    from bokeh.core.property.descriptors import PropertyDescriptor

    if getattr(PropertyDescriptor._get_default, "_rpam_cached", False):
        return True
    original = PropertyDescriptor._get_default

    def _get_default(self, obj):
        themed = obj.themed_values()
        if themed is not None and self.name in themed:
            return original(self, obj)
        key = (self, obj.__class__)
        value = _cache.get(key, _MISSING)
        if value is not _MISSING:
            return value
        value = original(self, obj)
        if self.name not in obj._unstable_default_values and _immutable(value):
            _cache[key] = value
        return value

    _get_default._rpam_cached = True
    _get_default._rpam_original = original
    PropertyDescriptor._get_default = _get_default
    _cache_lookups()
    return True


def _cache_lookups():
    from types import MappingProxyType

    from bokeh.core.has_props import HasProps
    from bokeh.core.property.descriptors import PropertyDescriptor

    themed, overridden = HasProps.themed_values, HasProps.__dict__["_overridden_defaults"].__func__
    unstable = PropertyDescriptor.has_unstable_default
    _originals.update(themed_values=themed, _overridden_defaults=overridden,
                      has_unstable_default=unstable)

    def themed_values(self):
        try:
            return self.__dict__.get("__themed_values__")
        except AttributeError:  # no instance dict: Bokeh's own lookup
            return themed(self)

    merged = {}

    def _overridden_defaults(cls):
        value = merged.get(cls)
        if value is None:
            value = merged[cls] = MappingProxyType(overridden(cls))
        return value

    answers = {}

    def has_unstable_default(self, obj):
        key = (self, obj.__class__)
        value = answers.get(key)
        if value is None:
            value = answers[key] = bool(unstable(self, obj))
        return value

    HasProps.themed_values = themed_values
    HasProps._overridden_defaults = classmethod(_overridden_defaults)
    PropertyDescriptor.has_unstable_default = has_unstable_default


def uninstall():
    """Bokeh's own ``_get_default`` and lookups back (for the tests that compare them)."""
    from bokeh.core.property.descriptors import PropertyDescriptor

    original = getattr(PropertyDescriptor._get_default, "_rpam_original", None)
    if original is not None:
        PropertyDescriptor._get_default = original
    _cache.clear()
    from bokeh.core.has_props import HasProps

    if "themed_values" in _originals:
        HasProps.themed_values = _originals.pop("themed_values")
    if "_overridden_defaults" in _originals:
        HasProps._overridden_defaults = classmethod(_originals.pop("_overridden_defaults"))
    if "has_unstable_default" in _originals:
        PropertyDescriptor.has_unstable_default = _originals.pop("has_unstable_default")


def cached_values():
    """The values remembered so far (for tests)."""
    return list(_cache.values())
