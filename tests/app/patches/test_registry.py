"""patches/__init__.py: the registry and the gate. A patch is used only on the Panel/Bokeh
pairs it was checked on (RPAM_PATCHES=auto), none with off, all with on; a bad value is one
line; a patch whose install raises leaves the library as it was; the process patches are
installed once per process and one line says how many are in use."""

import logging
import sys
import types

import pytest

pytest.importorskip("panel")
from rpam_explorer import patches  # noqa: E402
from rpam_explorer.patches import Patch  # noqa: E402

OTHER = ("1.8.10", "3.8.2")


@pytest.fixture
def fresh():
    """This process's decision set aside for the test, and put back after it."""
    saved = dict(patches._state)
    patches.reset()
    yield patches
    patches.reset()
    patches._state.update(saved)


def test_every_patch_is_checked_on_the_lock_and_names_what_it_touches():
    assert len({p.name for p in patches.PATCHES}) == len(patches.PATCHES)
    for p in patches.PATCHES:
        assert patches.LOCK in p.checked_on and p.touches and p.upstream and p.tests, p.name
        assert p.scope in ("process", "session") and (bool(p.replaces) == (p.scope == "process")), p.name
        assert p.share is None or p.share > -1, p.name  # (off - on) / on: above -1
        for spec in p.replaces:  # every declared attribute can be found
            patches._resolve(spec)


def test_on_versions_no_patch_was_checked_on_none_is_used_and_one_line_says_so(fresh):
    state = fresh.decide(environ={}, installed=OTHER)
    assert not any(state["active"].values())
    n = len(fresh.PATCHES)
    assert fresh.summary() == (f"Panel 1.8.10, Bokeh 3.8.2: 0 of {n} patches active; {n} not checked on "
                               "these versions (stock behaviour)")
    assert not fresh.active("defaults") and not fresh.active("panes")


def test_a_patch_is_used_only_on_a_pair_it_was_checked_on(fresh, monkeypatch):
    one = Patch("x", "w", ("t",), "none filed", (OTHER,), ("t",), "copies:copied")
    monkeypatch.setattr(fresh, "PATCHES", (*fresh.PATCHES, one))
    monkeypatch.setitem(fresh.BY_NAME, "x", one)
    state = fresh.decide(environ={}, installed=OTHER)
    assert [k for k, v in state["active"].items() if v] == ["x"]
    n = len(fresh.PATCHES)
    assert fresh.summary().startswith(f"Panel 1.8.10, Bokeh 3.8.2: 1 of {n} patches active; {n - 1} not checked")
    fresh.reset()
    state = fresh.decide(environ={}, installed=patches.LOCK)
    assert not state["active"]["x"] and all(v for k, v in state["active"].items() if k != "x")


def test_on_forces_them_all_and_off_uses_none(fresh):
    n = len(fresh.PATCHES)
    state = fresh.decide(environ={"RPAM_PATCHES": "on"}, installed=OTHER)
    assert all(state["active"].values())
    assert fresh.summary() == (f"Panel 1.8.10, Bokeh 3.8.2: {n} of {n} patches active; {n} forced on "
                               "(RPAM_PATCHES=on) where not checked")
    fresh.reset()
    state = fresh.decide(environ={"RPAM_PATCHES": "off"}, installed=patches.LOCK)
    assert not any(state["active"].values())
    assert fresh.summary().endswith(f": 0 of {n} patches active; {n} off (RPAM_PATCHES=off: stock behaviour)")


def test_skip_leaves_the_named_ones_out(fresh):
    state = fresh.decide(environ={"RPAM_PATCHES_SKIP": "copies, pages"}, installed=patches.LOCK)
    assert [k for k, v in state["active"].items() if not v] == ["pages", "copies"]
    assert "; 2 left out (RPAM_PATCHES_SKIP): pages, copies" in fresh.summary()


@pytest.mark.parametrize("env,message", [
    ({"RPAM_PATCHES": "maybe"}, "RPAM_PATCHES = 'maybe' is not allowed: one of auto, off, on (default auto)"),
    ({"RPAM_PATCHES_SKIP": "copies,nope"}, "RPAM_PATCHES_SKIP = 'copies,nope' is not allowed: nope is no patch"),
])
def test_a_bad_setting_is_one_line_naming_it_and_the_allowed_values(env, message):
    with pytest.raises(patches.PatchesConfigError) as err:
        patches.settings(env)
    assert str(err.value).startswith(message) and "\n" not in str(err.value)


def test_the_serve_command_stops_on_a_bad_setting_with_one_line_and_status_2(monkeypatch, capsys):
    from rpam_explorer import serving

    monkeypatch.setenv("RPAM_PATCHES", "sometimes")
    with pytest.raises(SystemExit) as stop:
        serving.main(prefix="rpam explore: error")
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert err == ("rpam explore: error: RPAM_PATCHES = 'sometimes' is not allowed: one of auto, off, on "
                   "(default auto)\n")


@pytest.fixture
def target(monkeypatch):
    """A module with a class whose attributes a patch replaces."""
    mod = types.ModuleType("rpam_patch_target")

    class T:
        a = 1

        def b(self):
            return "b"

    mod.T, mod.f = T, len
    monkeypatch.setitem(sys.modules, mod.__name__, mod)
    return mod


def test_a_patch_whose_install_raises_midway_leaves_every_attribute_as_it_was(target, caplog):
    T = target.T
    before = dict(vars(T)), target.f
    p = Patch("midway", "w", ("t",), "none filed", (patches.LOCK,), ("t",), "x:y", "process",
              ("rpam_patch_target:T.a", "rpam_patch_target:T.b", "rpam_patch_target:T.c", "rpam_patch_target:f"))

    def install():
        T.a = 2
        T.b = lambda self: "patched"
        T.c = "new"
        target.f = max
        raise RuntimeError("library changed")

    with caplog.at_level(logging.WARNING, logger="bokeh.server.rpam_patches"):
        assert patches.install_one(p, install) is False
    assert dict(vars(T)) == before[0] and target.f is before[1] and not hasattr(T, "c")
    assert T().b() == "b"
    lines = [r.getMessage() for r in caplog.records if r.name == "bokeh.server.rpam_patches"]
    assert lines == ["patch midway not installed (RuntimeError: library changed); stock behaviour kept"]


def test_a_real_patch_that_fails_midway_is_rolled_back_and_not_marked_active(fresh, monkeypatch):
    """defaults.py replaces nine attributes of Bokeh; its last step raising puts back the
    eight before it, and the patch is not in use."""
    from rpam_explorer.patches import defaults

    p = fresh.BY_NAME["defaults"]
    was = fresh._resolve(p.replaces[0])
    was_installed = getattr(getattr(*was), "_rpam_cached", False)
    defaults.uninstall()
    stock = [(o, a, vars(o).get(a)) for o, a in map(fresh._resolve, p.replaces)]

    def fail():
        raise RuntimeError("DataSpec changed")

    monkeypatch.setattr(defaults, "_value_checks_once", fail)
    monkeypatch.setattr(fresh, "PATCHES", (p,))
    try:
        state = fresh.install(environ={}, installed=patches.LOCK)
        assert state["active"]["defaults"] is False and state["why"]["defaults"] == "failed"
        assert [(o, a, vars(o).get(a)) for o, a, _ in stock] == stock
        assert "1 failed to install (stock behaviour): defaults" in fresh.summary()
    finally:
        defaults.uninstall()  # its own bookkeeping cleared
        monkeypatch.undo()
        if was_installed:
            defaults.cache_stable_defaults()


def test_the_process_patches_are_installed_once_per_process(fresh, monkeypatch):
    calls = []
    monkeypatch.setattr(fresh, "install_one", lambda p, install=None: calls.append(p.name) or True)
    fresh.install(environ={}, installed=patches.LOCK)
    fresh.install(environ={}, installed=patches.LOCK)
    from rpam_explorer import serving

    serving.process_hooks()
    assert calls == [p.name for p in fresh.PATCHES if p.scope == "process"]


def test_the_line_is_logged_once_per_process(fresh, caplog):
    fresh.decide(environ={}, installed=patches.LOCK)
    with caplog.at_level(logging.INFO, logger="bokeh.server.rpam_patches"):
        fresh.report()
        fresh.report()
    lines = [r.getMessage() for r in caplog.records if r.name == "bokeh.server.rpam_patches"]
    n = len(fresh.PATCHES)
    assert lines == [f"Panel 1.9.6, Bokeh 3.9.2: {n} of {n} patches active"]


def test_with_patches_off_a_session_builds_with_panels_own_panes_and_figures(fresh):
    """RPAM_PATCHES=off: an Explorer builds in-process, its panes are Panel's own, its figures
    made afresh (not copies), its widgets keep Panel's debounce, and it solves and plots."""
    import panel as pn
    from bokeh.document import Document
    from panel.pane.base import PaneBase

    from rpam_explorer import Explorer
    from rpam_explorer.patches import copies, panes

    fresh.decide(environ={"RPAM_PATCHES": "off"})
    ex = Explorer()
    doc = Document()
    doc.add_root(ex.__panel__().get_root(doc))
    shown = ex.__panel__().select(PaneBase)
    assert shown and not any(isinstance(p, panes.LayoutWhenAsked) for p in shown)
    assert any(isinstance(p, pn.pane.Bokeh) for p in shown)
    assert all(w._debounce == type(w)._debounce for w in ex.__panel__().select(pn.widgets.Widget)
               if hasattr(w, "_debounce"))
    assert ex.figures is not copies.template(type(ex.figures).__qualname__)
    ys = ex.figures.src_theta["double-shearing"].data["ys"][0]
    assert len(ys) > 10
    ex.state.phi = 40.0
    assert ex.view.params["phi"] == 40.0 and list(ex.figures.src_theta["double-shearing"].data["ys"][0]) != list(ys)


@pytest.mark.server
def test_a_served_session_with_patches_off_gets_its_document_and_the_log_says_so():
    """``RPAM_PATCHES=off python -m app.serve``: a page's session is built with stock Panel and
    Bokeh, its document holds the solved curves, and the log has the one line."""
    from ..test_serve import _opened, _run_in_thread, _wsclient, served

    s = served.start_server(env={"RPAM_PATCHES": "off"})
    try:
        wsclient = _wsclient()

        async def run():
            session, doc = await _opened(wsclient, s)
            await session.close()
            return doc

        doc = _run_in_thread(run, 120)
        curves = [d for d in wsclient._walk(doc) if d.get("type") == "object" and d.get("name") == "ColumnDataSource"
                  and "ys" in str(d.get("attributes", {}).get("data", ""))[:2000]]
        assert curves
        n = len(patches.PATCHES)
        log = s.log()
        assert log.count("patches active") == 1
        assert f"0 of {n} patches active; {n} off (RPAM_PATCHES=off: stock behaviour)" in log
    finally:
        served.stop_server(s)


def test_every_patch_has_its_measured_worth_and_a_speed_patch_pays():
    """Each registered patch carries its measured share of a session's CPU and why it is kept;
    one kept only for speed buys at least KEEP_SHARE (issue 31: drop what does not pay)."""
    from rpam_explorer import patches

    assert set(patches.MEASURED) == set(patches.BY_NAME)
    for p in patches.PATCHES:
        assert p.share is not None and p.kept_for, p.name
        if p.kept_for.startswith("speed"):
            assert p.share >= patches.KEEP_SHARE, (p.name, p.share)
        else:
            assert p.kept_for.split(":")[0] in ("correctness", "security", "latency"), p.name
