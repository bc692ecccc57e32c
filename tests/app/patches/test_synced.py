"""patches/synced.py: Panel's synced parameters read once per model made, compared with Panel's."""

import pytest

pytest.importorskip("panel")
from rpam_explorer import Explorer  # noqa: E402
from .._helpers import _made_without_arguments  # noqa: E402


def test_panels_init_params_read_once_give_panels_values():
    """synced.py: Panel's Syncable._init_params with the synced parameters read once gives
    Panel's values, the same objects in the same order, for every Panel class that uses it
    and can be made without arguments (more than 60), and for the widgets of a session's
    sidebar; a class with its own method keeps it; uninstalling gives Panel's back."""
    from panel.reactive import Syncable

    from rpam_explorer.patches import synced
    from rpam_explorer.patches.workarounds import parts

    assert synced.synced_params_once() and synced.synced_params_once()
    ours = Syncable._init_params
    panels = ours._rpam_original
    assert ours is not panels
    # (a class with its own method, e.g. the panes', keeps it: not compared)
    objects = _made_without_arguments(Syncable, keep=lambda cls: cls._init_params is ours)
    assert len(objects) > 60
    ex = Explorer()
    objects += [part for w in ex.controls.widgets.values() for part in parts(w)]
    for obj in objects:
        a, b = list(ours(obj).items()), list(panels(obj).items())
        assert [k for k, _ in a] == [k for k, _ in b], type(obj)
        assert all(x is y or x == y for (_, x), (_, y) in zip(a, b)), type(obj)
    synced.uninstall()
    try:
        assert Syncable._init_params is panels
    finally:
        synced.synced_params_once()
    assert Syncable._init_params is not panels
