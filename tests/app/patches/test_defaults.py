"""patches/defaults.py: Bokeh's property defaults, lookups, walks and serialisation, each
compared with Bokeh's own code.
"""

import pytest

pytest.importorskip("panel")
from .._helpers import _document_json, _opened, ys  # noqa: E402


def test_values_given_to_a_model_being_made_are_set_as_bokehs_setattr_sets_them(monkeypatch):
    """defaults._plain: a plain property's value given when a model is made is set as
    Bokeh's ``__set__`` sets it: the same values kept (one equal to the default left unset),
    the same per-instance defaults, containers owned by the model (a later change of one
    reaches the model's callbacks), and every other name through ``setattr`` (its errors
    too)."""
    from bokeh.models import ColumnDataSource, Div, Legend, LegendItem, MultiLine, Slider, TabPanel, Tabs

    from rpam_explorer.patches import defaults

    defaults.cache_stable_defaults()
    fast = defaults._plain

    def made(cls, **kw):
        return cls(**kw)

    cases = [(Slider, dict(start=0, end=1, value=0.5, step=0.1, title="x", css_classes=["a"],
                           margin=(5, 10), width=300, sizing_mode="fixed", visible=True)),
             (Div, dict(text="<b>hi</b>", styles={"color": "red"}, tags=[], name=None)),
             (Legend, dict(items=[LegendItem(label="a")], click_policy="hide", ncols=2)),
             (MultiLine, dict(xs="xs", ys="ys", line_color="color", line_width=2, line_dash="dotted")),
             (ColumnDataSource, dict(data={"x": [1, 2]}, name="src")),
             (Tabs, dict(tabs=[TabPanel(child=Div(), title="t")], active=0))]
    for cls, kw in cases:
        monkeypatch.setattr(defaults, "_plain", lambda c: {})  # every value through setattr
        bokehs = made(cls, **kw)
        monkeypatch.setattr(defaults, "_plain", fast)
        ours = made(cls, **kw)
        assert set(ours._property_values) == set(bokehs._property_values), cls
        assert set(ours._unstable_default_values) == set(bokehs._unstable_default_values), cls
        assert _normal(ours.properties_with_values(include_defaults=False)) == \
            _normal(bokehs.properties_with_values(include_defaults=False)), cls
    assert "visible" not in made(Slider, visible=True)._property_values  # the default: not set
    s = made(Slider, start=0, end=1, value=0.5, css_classes=["a"])
    events = []
    s.on_change("css_classes", lambda attr, old, new: events.append((list(old), list(new))))
    s.css_classes.append("b")
    assert events == [(["a"], ["a", "b"])]
    with pytest.raises(AttributeError, match="unexpected attribute 'no_such'"):
        Slider(no_such=1)


def test_data_spec_values_serialise_as_bokehs_own():
    """defaults._value_checks_once: a data spec's value (a fixed value, a field name, a
    colour, a dict, a value with units) serialises as with Bokeh's own method, and the
    check it keeps per property is made once."""
    from bokeh.core.property.dataspec import DataSpec
    from bokeh.models import Circle, MultiLine, Scatter, Text, VStrip

    from rpam_explorer.patches import defaults

    defaults.cache_stable_defaults()
    ours = DataSpec.to_serializable
    bokehs = ours.__wrapped__
    cases = [(Scatter, "size", 11), (Scatter, "size", "sizes"), (Scatter, "fill_color", "color"),
             (Scatter, "fill_color", "#1f5fa8"), (Scatter, "fill_color", "firebrick"),
             (Scatter, "fill_color", (10, 20, 30)), (MultiLine, "line_color", "color"),
             (MultiLine, "line_width", 2), (MultiLine, "xs", "xs"), (VStrip, "x0", "x0"),
             (VStrip, "fill_alpha", 0.08), (Scatter, "marker", "circle"), (Scatter, "angle", 0.5),
             (Circle, "radius", 3), (Text, "text", "label"), (Scatter, "size", {"field": "s"}),
             (Scatter, "size", {"value": 4}), (Scatter, "fill_color", None)]
    for cls, name, value in cases:
        glyph = cls()
        prop = glyph.lookup(name).property
        a, b = bokehs(prop, glyph, name, value), ours(prop, glyph, name, value)
        assert type(a) is type(b) and a == b, (cls.__name__, name, value, a, b)
    check = Scatter.lookup("size").property._rpam_fixed_value
    ours(Scatter.lookup("size").property, Scatter(), "size", 3)
    assert Scatter.lookup("size").property._rpam_fixed_value is check


def test_cached_bokeh_defaults_serialise_the_same_document():
    """defaults.py remembers Bokeh's immutable property defaults per (property, class): the
    document of a session is the same JSON with it as with Bokeh's own code, and nothing
    cached is mutable (so nothing a session could change is shared). The figures are made
    afresh here (not copied, copies.py), so that each document's every model is made by the
    code compared."""
    from rpam_explorer.patches import copies, defaults

    defaults.uninstall()
    copies.ENABLED = False
    try:
        plain = _document_json()
        assert defaults.cache_stable_defaults() and defaults.cache_stable_defaults()
        first = _document_json()  # fills the cache
        again = _document_json()  # reads it
        assert len(defaults.cached_values()) > 400  # (property, class) pairs of the session's models
        assert all(isinstance(v, (type(None), bool, int, float, str, tuple))
                   for v in defaults.cached_values())
        for other in (first, again):  # (pytest's diff of two 0.2 MB strings takes minutes)
            if other != plain:
                k = next(k for k, (a, b) in enumerate(zip(plain, other)) if a != b)
                pytest.fail(f"differs at {k}: {plain[k - 200:k + 100]!r} / {other[k - 200:k + 100]!r}")
    finally:
        copies.ENABLED = True
        defaults.cache_stable_defaults()


def test_a_walk_finds_the_models_bokehs_own_walk_finds_in_its_order():
    """defaults.py's walk (values taken from where a plain descriptor's read takes them,
    immutable defaults skipped) finds the models Bokeh's own walk finds, in the same order:
    over a session's document as opened, after changes that set, replace and empty its
    containers, and for a themed model; a required property left unset is refused as by
    Bokeh."""
    import bokeh.model.util as model_util
    from bokeh.core.property.descriptors import UnsetValueError
    from bokeh.models import Div, Slider
    from bokeh.models.dom import HTML
    from bokeh.themes import Theme

    from rpam_explorer.patches import defaults

    assert defaults.cache_stable_defaults()
    ours = (model_util.visit_immediate_value_references,
            model_util.visit_value_and_its_immediate_references)
    bokehs = (defaults._originals["visit_immediate_value_references"],
              defaults._originals["visit_value_and_its_immediate_references"])
    assert ours[0] is not bokehs[0] and ours[1] is not bokehs[1]

    def walked(*roots, walk):
        model_util.visit_immediate_value_references, model_util.visit_value_and_its_immediate_references = walk
        try:
            return [m.id for m in model_util.collect_models(*roots)]
        finally:
            model_util.visit_immediate_value_references, model_util.visit_value_and_its_immediate_references = ours

    def same(*roots):
        mine = walked(*roots, walk=ours)  # ours first: Bokeh's reads make the lazy containers
        assert mine == walked(*roots, walk=bokehs)
        return mine

    ex, doc = _opened()
    found = same(*doc.roots)
    assert len(found) == len(doc.models) > 250
    ex.state.chi = 5.0  # the eps_v plot made and placed
    ex.state.family = "phi"
    ex.state.models = ["double-shearing"]
    assert len(same(*doc.roots)) > len(found)
    themed = Slider(start=0, end=1, value=0.5, tags=[Div(text="in a list")])
    Theme(json={"attrs": {"Slider": {"title": "themed"}}}).apply_to_model(themed)
    assert len(same(themed)) == 2
    unset = HTML()
    unset.properties_with_values(include_defaults=False, include_undefined=True)  # holds Undefined
    for walk in (ours, bokehs):
        with pytest.raises(UnsetValueError):
            walked(unset, walk=walk)


def test_bokehs_theme_and_override_lookups_answer_as_bokehs_own():
    """defaults.py: HasProps.themed_values read from the instance's dict, each class's
    overridden defaults merged once and handed out read-only, and whether a property's
    default is made per instance answered once per (property, class), give what Bokeh's own
    methods give: for every Bokeh and Panel model class (every property of each that can be
    made without arguments), and for a model with a theme applied, one whose theme is taken
    away, and one never themed."""
    import types
    import warnings

    from bokeh.core.has_props import HasProps
    from bokeh.core.property.descriptors import PropertyDescriptor
    from bokeh.models import Slider
    from bokeh.themes import Theme

    from rpam_explorer.patches import defaults

    assert defaults.cache_stable_defaults()
    original = defaults._originals["_overridden_defaults"]
    classes = list(HasProps.model_class_reverse_map.values())
    assert len(classes) > 300
    for cls in classes:
        merged = cls._overridden_defaults()
        assert isinstance(merged, types.MappingProxyType) and dict(merged) == original(cls), cls
        assert cls._overridden_defaults() is merged  # merged once
    with pytest.raises(TypeError):
        merged["x"] = 1  # read-only: nothing a session could change is shared
    unstable = defaults._originals["has_unstable_default"]
    answered = 0
    for cls in classes:  # whether a default is made afresh per instance: per (property, class)
        try:
            with warnings.catch_warnings():  # deprecated models say so when made
                warnings.simplefilter("ignore")
                obj = cls()
        except Exception:  # a class that needs arguments (or is abstract) is not made
            continue
        for name in cls.properties(_with_props=True):
            desc = cls.lookup(name)
            if not isinstance(desc, PropertyDescriptor):  # an alias asks the property it names
                continue
            assert desc.has_unstable_default(obj) == bool(unstable(desc, obj)), (cls, name)
            answered += 1
    assert answered > 5000
    themed = defaults._originals["themed_values"]
    plain, s = Slider(start=0, end=1, value=0.5), Slider(start=0, end=1, value=0.5)
    Theme(json={"attrs": {"Slider": {"bar_color": "#123456"}}}).apply_to_model(s)
    assert s.themed_values() == themed(s) == {"bar_color": "#123456"} and s.bar_color == "#123456"
    assert plain.themed_values() is None and themed(plain) is None
    s.apply_theme({})  # taken away
    assert s.themed_values() is None and themed(s) is None and s.bar_color == plain.bar_color
    defaults.uninstall()
    try:
        assert HasProps.themed_values is themed and HasProps.__dict__["_overridden_defaults"].__func__ is original
        assert dict(Slider._overridden_defaults()) == original(Slider)
        assert PropertyDescriptor.has_unstable_default is unstable
    finally:
        defaults.cache_stable_defaults()


def _normal(value):
    """A property value with its models as their class names (ids differ between runs)."""
    from bokeh.core.has_props import HasProps

    if isinstance(value, HasProps):
        return ("model", type(value).__name__)
    if isinstance(value, dict):
        return ("dict", sorted((repr(k), _normal(v)) for k, v in value.items()))
    if isinstance(value, (list, tuple, set)):
        items = [_normal(v) for v in value]
        return (type(value).__name__, sorted(items, key=repr) if isinstance(value, set) else items)
    return ("value", repr(value))


def _models_made(cls):
    import warnings

    try:
        with warnings.catch_warnings():  # deprecated models say so when made
            warnings.simplefilter("ignore")
            return cls()
    except Exception:  # a class that needs arguments (or is abstract) is not made
        return None


def _what_bokeh_sees(classes):
    """For each class that can be made without arguments, made fresh: what it serialises
    (include_defaults False and True, and with unset properties), every property's value,
    which models a walk finds, and what it serialises after one of its empty containers (its
    tags) is changed in place. A required property left unset: Bokeh's refusal, as text."""
    import warnings

    from bokeh.core.property.descriptors import UnsetValueError
    from bokeh.model import Model
    from bokeh.model.util import collect_models

    def attempt(fn):
        try:
            return fn()
        except UnsetValueError as exc:
            return ("unset", str(exc).split(".", 1)[-1])  # (the model's id differs)

    def seen(obj):
        sent = obj.properties_with_values
        got = [attempt(lambda: sorted(sent(include_defaults=False, include_undefined=True))),
               attempt(lambda: _normal(sent(include_defaults=False))),
               attempt(lambda: sorted(type(m).__name__ for m in collect_models(obj)))
               if isinstance(obj, Model) else None]
        got += [(k, attempt(lambda: _normal(getattr(obj, k)))) for k in sorted(obj.properties())]
        if "tags" in obj.properties():
            obj.tags.append("x")
            got.append(attempt(lambda: _normal(sent(include_defaults=False))))
        got.append(attempt(lambda: _normal(sent(include_defaults=True))))
        return got

    result = {}
    for cls in classes:
        obj = _models_made(cls)
        if obj is not None:
            with warnings.catch_warnings():  # deprecated properties say so when read
                warnings.simplefilter("ignore")
                result[cls] = seen(obj)
    return result


def test_empty_container_defaults_made_when_read_serialise_and_walk_as_bokehs_own():
    """defaults.py makes an empty list, dict or set default when it is first read, serialises
    only the properties that are set (or made per instance, themed or required), and a walk
    skips the empty containers not yet made: for every Bokeh and Panel model class, made
    fresh, what it serialises (with and without defaults), every property's value, which
    models a walk finds, and a change in place of an empty container are what Bokeh's own
    code gives; a required property left unset is refused as by Bokeh; and uninstalling
    gives Bokeh's methods back."""
    import bokeh.model.util as model_util
    from bokeh.core.has_props import HasProps
    from bokeh.models import GlyphRenderer

    from rpam_explorer.patches import defaults

    classes = list(HasProps.model_class_reverse_map.values())
    defaults.uninstall()
    try:
        bokeh_init = HasProps.__init__
        bokeh_query = HasProps.query_properties_with_values
        bokeh_walk = model_util.visit_immediate_value_references
        plain = _what_bokeh_sees(classes)
        assert defaults.cache_stable_defaults()
        assert HasProps.__init__ is not bokeh_init
        assert model_util.visit_immediate_value_references is not bokeh_walk
        ours = _what_bokeh_sees(classes)
        assert len(plain) > 250 and ours.keys() == plain.keys()
        refused = plain[GlyphRenderer][1]  # a renderer with no glyph nor source: refused
        assert refused[0] == "unset" and ours[GlyphRenderer][1] == refused
        for cls in plain:
            assert ours[cls] == plain[cls], cls
        lazy = [name for cls in plain for name in defaults._plans.get(cls, ((), ()))[1]]
        assert len(lazy) > 1000 and "tags" in lazy and "css_classes" in lazy  # the containers left for later
        defaults.uninstall()
        assert HasProps.__init__ is bokeh_init and HasProps.query_properties_with_values is bokeh_query
        assert model_util.visit_immediate_value_references is bokeh_walk
    finally:
        defaults.cache_stable_defaults()
