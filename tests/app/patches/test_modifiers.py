"""patches/modifiers.py: Panel's design modifiers worked out once per class, compared with Panel's."""

import contextlib

import pytest

pytest.importorskip("panel")
from .._helpers import _document_json, _made_without_arguments, _opened  # noqa: E402


def test_design_modifiers_once_per_class_are_panels(tmp_path):
    """modifiers.py: the design modifiers kept per (design, component class, theme class)
    are Panel's, for every Panel component class that can be made without arguments (more
    than 100) under every design and theme Panel has, served or not; each call hands out a
    new dict and stylesheet list; a theme with a stylesheet of its own gets Panel's method;
    a session's document is the same JSON with it as without."""
    from bokeh.document import Document
    from panel.io.state import set_curdoc
    from panel.theme import THEMES, Bootstrap, Design, Fast, Material, Native
    from panel.viewable import Viewable

    from rpam_explorer.patches import modifiers

    assert modifiers.modifiers_once_per_class() and modifiers.modifiers_once_per_class()
    ours = Design._get_modifiers.__func__
    panels = ours._rpam_original
    assert ours is not panels

    objects = _made_without_arguments(Viewable)
    assert len(objects) > 100
    compared = 0

    class Served(Document):  # what _get_modifiers asks of a served session's document
        session_context = object()

    served = Served()
    for design in (Design, Native, Bootstrap, Material, Fast):
        for theme in THEMES.values():
            for doc in (None, served):
                with set_curdoc(doc) if doc is not None else contextlib.nullcontext():
                    for obj in objects:
                        for isolated in (True, False):
                            a = ours(design, obj, theme(), isolated)
                            b = panels(design, obj, theme(), isolated)
                            assert a == b, (design, type(obj), theme, isolated)
                            c = ours(design, obj, theme(), isolated)
                            assert c == a and c[0] is not a[0]
                            if "stylesheets" in a[0]:
                                assert c[0]["stylesheets"] is not a[0]["stylesheets"]
                            compared += 1
    assert compared > 4000
    (tmp_path / "own.css").write_text(":host { color: #123456; }")
    own = Native._themes["default"](css=str(tmp_path / "own.css"))
    n = len(ours._rpam_cache)
    ours(Native, objects[0], own, True)
    assert len(ours._rpam_cache) == n  # not kept
    with_it = _document_json()
    modifiers.uninstall()
    try:
        assert Design._get_modifiers.__func__ is panels
        assert _document_json() == with_it
    finally:
        assert modifiers.modifiers_once_per_class()
