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
before. tests/app/patches/test_defaults.py checks that a document serialises to the same JSON with and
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

And an empty list, dict or set default is made when it is first read, not when its model
is made (:func:`_lazy_empty_containers`). Bokeh's ``HasProps.__init__`` makes every default
that is made afresh per instance at once (``tags``, ``css_classes``, ``stylesheets``, the
event-callback dicts, ``renderers`` and the like: about 20 per model); serialising a model
(``query_properties_with_values`` with ``include_defaults=False``) then read every one of
its properties, defaults included, only to leave out those not set; and each walk over a
document's models read every property that may hold a model, the empty containers included.
Such a container, unchanged, is never serialised (Bokeh leaves out unchanged container
defaults) and holds no model, so: ``__init__`` still makes at once every other per-instance
default (a model such as a plot's toolbar, a ``Seq`` that is serialised, a default made by a
function), and an empty container the first time it is read, as Bokeh makes any default it
reads; serialising reads only the properties that are set, per-instance, themed or required
(a required property that is unset still raises as before); and a walk skips a property whose
default is such a container and which is neither set, made, nor themed. What a property
holds when read, what is serialised and which models a walk finds are Bokeh's: the tests
compare them with Bokeh's own code for every model class and for a session's document.

A walk over a document (Bokeh's ``collect_models``: adding a root, ``doc.models`` after a
freeze, Panel's JS-link scan, ``select``) read every property that may hold a model through
its descriptor, and looked up which those are, each time, for each model: about 30 µs per
model, 10 ms per walk of a session's 320 models; building a session walks it whole twice
(Panel's JS-link scan, the collection after the freeze of its steps) and each figure once,
and each page's GET walks the kept session's document (Panel's stylesheet patching). It now
takes, for a plain property (exactly Bokeh's ``PropertyDescriptor``, whose read returns
the value set, else the per-instance default made, else the default), the value from where
that read would take it (an ``Undefined`` is read, for Bokeh's refusal); skips a default
remembered here as immutable (it holds no model); and hoists Bokeh's per-call import and
type tests out of the value visitor (numbers, strings, None and arrays hold no model: Bokeh
does not look into arrays). Themed and other descriptors are read as before. The same
models are found in the same order (a test).

Serialising a model reads only its set, per-instance, themed and required properties (above),
in Bokeh's order, without going through the others one by one. And a data spec's value (a
glyph's ``size``, ``line_color``, ...) is serialised with Bokeh's method, but for the check
of whether the value is a fixed value rather than a field name: Bokeh made that check, a
property type with no state, anew for every value (:func:`_value_checks_once`), a fifth of
the time a session's document took to serialise (in-process, alternating: 10.7-11.5 against
13.6-14.7 ms). Each data spec makes its check once, with Bokeh's code.

A value given to a plain property when a model is made is set as Bokeh's descriptor sets
it, but without the attribute lookups and the change notification, which at that point
reach no one (:func:`_plain`): making Panel's ~115 models of a session 3 % faster, each
model about a fifth (a microbenchmark of sliders, text and spinners: 198-225 against
248-278 ms for 900).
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
    _lazy_empty_containers()
    _value_checks_once()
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


_plans: dict = {}


def _plan(cls, obj):
    """What ``cls``'s models make at once and what they may leave for later (per class):
    ``(eager, lazy, required)``: the (name, descriptor) pairs of the per-instance defaults
    made when a model is made, in Bokeh's order; the names whose default is an empty
    container that is never serialised unchanged; and the names with no default."""
    plan = _plans.get(cls)
    if plan is not None:
        return plan
    from bokeh.core.property.descriptors import PropertyDescriptor
    from bokeh.core.property.singletons import Undefined
    from bokeh.core.property.wrappers import PropertyValueContainer

    eager, lazy, required = [], set(), set()
    overrides = cls._overridden_defaults()
    for name in cls.properties(_with_props=True):
        desc = cls.lookup(name)
        raw = _MISSING
        if isinstance(desc, PropertyDescriptor):
            raw = overrides[name] if name in overrides else desc.property._default
            if raw is Undefined:
                required.add(name)
        if not desc.has_unstable_default(obj):
            continue
        # exactly Bokeh's plain descriptor (not a data spec's, nor an alias): an empty
        # list, dict or set that Bokeh wraps in a container (and so leaves out unchanged)
        if (type(desc) is PropertyDescriptor and type(raw) in (list, dict, set) and not raw
                and isinstance(desc.property.themed_default(cls, name, None), PropertyValueContainer)):
            lazy.add(name)
            continue
        eager.append((name, desc))
    plan = _plans[cls] = (tuple(eager), frozenset(lazy), frozenset(required))
    return plan


_ref_plans: dict = {}


def _ref_plan(cls):
    """``cls``'s properties that may hold a model, in Bokeh's order, as (name, descriptor,
    plain): plain when the descriptor is exactly Bokeh's ``PropertyDescriptor``, whose read
    returns the value set, else the per-instance default made, else the default."""
    plan = _ref_plans.get(cls)
    if plan is None:
        from bokeh.core.property.descriptors import PropertyDescriptor

        plan = []
        for name in cls.properties_with_refs():
            desc = cls.lookup(name)
            plan.append((name, desc, type(desc) is PropertyDescriptor))
        plan = _ref_plans[cls] = tuple(plan)
    return plan


_orders: dict = {}


def _order(cls):
    """{name: position} of ``cls``'s properties in Bokeh's order (``properties``)."""
    order = _orders.get(cls)
    if order is None:
        order = _orders[cls] = {name: k for k, name in enumerate(cls.properties(_with_props=True))}
    return order


_plains: dict = {}


def _plain(cls):
    """{name: descriptor} of ``cls``'s properties whose descriptor is exactly Bokeh's
    ``PropertyDescriptor``. A value given to such a property when its model is made is set
    as Bokeh's ``__set__`` sets it (prepared, compared with the default, kept unless equal,
    a container told its owner), without what that does for a model already made: the
    ``HasProps.__setattr__`` lookups, the read-only check (a model being made may set a
    read-only property), and the change notification, which reaches no one: a model being
    made has no callback and no document (``PropertyCallbackManager.trigger``,
    ``Model.trigger``). Every other descriptor (data specs, aliases, units, column data) and
    every other name go through ``setattr`` as before."""
    plain = _plains.get(cls)
    if plain is None:
        from bokeh.core.property.descriptors import PropertyDescriptor

        plain = {}
        for name in cls.properties(_with_props=True):
            desc = cls.lookup(name)
            if type(desc) is PropertyDescriptor:
                plain[name] = desc
        _plains[cls] = plain
    return plain


def _value_checks_once():
    """A data spec's check of whether a value is a fixed value (not a field name), made once
    per property: Bokeh's ``DataSpec.to_serializable`` made it anew for every value it
    serialised (``self.value_type.replace(String, Nothing())``, a new tree of property
    objects each time: a fifth of serialising a session's document). The check it makes is
    a property type, which holds no state; each data spec keeps its own, made by Bokeh's
    code the first time it is needed, and the rest is Bokeh's method."""
    if "DataSpec.to_serializable" in _originals:
        return
    from bokeh.core.property.dataspec import DataSpec
    from bokeh.core.property.nothing import Nothing
    from bokeh.core.property.primitive import String
    from bokeh.core.property.vectorization import Field, Value

    original = DataSpec.to_serializable

    def to_serializable(self, obj, name, val):
        check = self.__dict__.get("_rpam_fixed_value")
        if check is None:
            check = self._rpam_fixed_value = self.value_type.replace(String, Nothing())
        try:
            check.validate(val, False)
            return Value(val)
        except ValueError:
            pass
        if isinstance(val, str):
            return Field(val)
        return val

    to_serializable.__wrapped__ = original
    to_serializable.__doc__ = original.__doc__
    _originals["DataSpec.to_serializable"] = original
    DataSpec.to_serializable = to_serializable


def _lazy_empty_containers():
    """Empty container defaults made when first read (see the module's docstring)."""
    from dataclasses import is_dataclass

    import bokeh.model.util as model_util
    import numpy as np
    from bokeh.core.has_props import HasProps
    from bokeh.core.property.descriptors import UnsetValueError
    from bokeh.core.property.singletons import Intrinsic, Undefined
    from bokeh.core.property.wrappers import PropertyValueContainer
    from bokeh.model import Model

    if "HasProps.__init__" in _originals:
        return
    init = HasProps.__init__
    query = HasProps.query_properties_with_values
    visit_refs = model_util.visit_immediate_value_references
    visit_value = model_util.visit_value_and_its_immediate_references
    # values that hold no model: Bokeh's scalars, and arrays (which it does not look into)
    _NO_REFS = frozenset({int, float, str, bool, type(None), np.ndarray})

    def __init__(self, **properties):  # Bokeh's, but for the lazy containers
        super(HasProps, self).__init__()
        self._property_values = {}
        self._unstable_default_values = {}
        self._unstable_themed_values = {}
        plain = _plain(self.__class__)
        for name, value in properties.items():
            if value is Undefined or value is Intrinsic:
                continue
            desc = plain.get(name)
            if desc is None:
                setattr(self, name, value)
                continue
            # Bokeh's PropertyDescriptor.__set__ and _set for a model being made: nothing is
            # set yet, and nothing is told (no callback, no document) (see _plain)
            prop = desc.property
            value = prop.prepare_value(self, name, value)
            old = desc._get(self)
            if prop.matches(value, old):
                continue
            if old is not value:
                if isinstance(old, PropertyValueContainer):
                    old._unregister_owner(self, desc)
                desc._set_value(self, value)
        for name, desc in _plan(self.__class__, self)[0]:
            if name not in properties:
                desc._get(self)  # this fills-in `_unstable_*_values`
        self._initialized = True

    def query_properties_with_values(self, query_fn, *, include_defaults=True, include_undefined=False):
        if include_defaults:
            return query(self, query_fn, include_defaults=True, include_undefined=include_undefined)
        # Bokeh's loop, which read every property before leaving out those not selected
        selected = set(self._property_values) | set(self._unstable_default_values)
        themed_values = self.themed_values()
        themed_keys = set(themed_values) if themed_values is not None else set()
        selected |= themed_keys
        required = _plan(self.__class__, self)[2]
        order = _order(self.__class__)
        result = {}
        # Bokeh's order (that of ``properties``), over the selected and required keys only
        for key in sorted((k for k in selected | required if k in order), key=order.__getitem__):
            descriptor = self.lookup(key)
            if not query_fn(descriptor):
                continue
            try:
                value = descriptor.get_value(self)
            except UnsetValueError:
                if include_undefined:
                    value = Undefined
                else:
                    raise
            else:
                if key not in selected:
                    continue
                if key not in themed_keys:
                    if isinstance(value, PropertyValueContainer) and key in self._unstable_default_values:
                        continue
            result[key] = value
        return result

    def visit_immediate_value_references(value, visitor):
        if isinstance(value, HasProps):
            cls = value.__class__
            lazy = _plan(cls, value)[1]
            made, per_instance = value._property_values, value._unstable_default_values
            themed = value.themed_values() or ()
            for attr, desc, plain in _ref_plan(cls):
                if plain and attr not in themed:
                    # what Bokeh's read of a plain descriptor returns, without the read (an
                    # Undefined value is read, for Bokeh's refusal)
                    held = made.get(attr, _MISSING)
                    if held is _MISSING:
                        held = per_instance.get(attr, _MISSING)
                    if held is not _MISSING and held is not Undefined:
                        visit_value_fast(held, visitor)
                        continue
                    if held is _MISSING and (attr in lazy or (desc, cls) in _cache):
                        continue  # an empty container not made yet, or an immutable default
                elif attr in lazy and attr not in made and attr not in per_instance and attr not in themed:
                    continue  # an empty container not made yet: no model in it
                visit_value_fast(getattr(value, attr), visitor)
        else:
            visit_value_fast(value, visitor)

    def visit_value_fast(obj, visitor):  # Bokeh's, with its imports and type tests hoisted
        typ = type(obj)
        if typ in _NO_REFS:
            return
        if typ is list or issubclass(typ, (list, tuple)):
            for item in obj:
                visit_value_fast(item, visitor)
        elif issubclass(typ, dict):
            for key, item in obj.items():
                visit_value_fast(key, visitor)
                visit_value_fast(item, visitor)
        elif issubclass(typ, HasProps):
            if issubclass(typ, Model):
                visitor(obj)
            else:
                visit_immediate_value_references(obj, visitor)
        elif is_dataclass(obj):
            for _, item in model_util.entries(obj):
                visit_value_fast(item, visitor)

    _originals.update({"HasProps.__init__": init, "query_properties_with_values": query,
                       "visit_immediate_value_references": visit_refs,
                       "visit_value_and_its_immediate_references": visit_value})
    HasProps.__init__ = __init__
    HasProps.query_properties_with_values = query_properties_with_values
    model_util.visit_immediate_value_references = visit_immediate_value_references
    model_util.visit_value_and_its_immediate_references = visit_value_fast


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
    if "HasProps.__init__" in _originals:
        import bokeh.model.util as model_util

        HasProps.__init__ = _originals.pop("HasProps.__init__")
        HasProps.query_properties_with_values = _originals.pop("query_properties_with_values")
        model_util.visit_immediate_value_references = _originals.pop("visit_immediate_value_references")
        model_util.visit_value_and_its_immediate_references = _originals.pop(
            "visit_value_and_its_immediate_references")
    if "DataSpec.to_serializable" in _originals:
        from bokeh.core.property.dataspec import DataSpec

        DataSpec.to_serializable = _originals.pop("DataSpec.to_serializable")
    _plans.clear()
    _ref_plans.clear()
    _orders.clear()
    _plains.clear()


def cached_values():
    """The values remembered so far (for tests)."""
    return list(_cache.values())
