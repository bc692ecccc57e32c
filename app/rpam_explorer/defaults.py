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
"""

from __future__ import annotations

_IMMUTABLE = (type(None), bool, int, float, str)
_MISSING = object()
_cache: dict = {}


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
    return True


def uninstall():
    """Bokeh's own ``_get_default`` back (for the test that compares the two)."""
    from bokeh.core.property.descriptors import PropertyDescriptor

    original = getattr(PropertyDescriptor._get_default, "_rpam_original", None)
    if original is not None:
        PropertyDescriptor._get_default = original
    _cache.clear()


def cached_values():
    """The values remembered so far (for tests)."""
    return list(_cache.values())
