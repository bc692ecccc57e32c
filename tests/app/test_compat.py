"""compat.py: the supported window of Panel and Bokeh in one place; outside it one line
saying what is installed, what is supported and the pip command that fixes it."""

import pytest

pytest.importorskip("panel")
from rpam_explorer import compat  # noqa: E402

FIX = 'pip install "panel>=1.8.0,<2" "bokeh>=3.7.1,<4"'


@pytest.mark.parametrize("panel,bokeh,ok", [
    ("1.9.6", "3.9.2", True), ("1.8.0", "3.7.1", True), ("1.8.0", "3.7.0", False), ("1.8.10", "3.8.2", True),
    ("1.6.3", "3.6.3", False), ("2.0.0", "3.9.2", False), ("1.9.6", "4.0.0", False), ("1.9.6", "3.7.1rc1", True),
])
def test_the_window_is_checked_against_the_installed_versions(panel, bokeh, ok):
    message = compat.problem({"panel": panel, "bokeh": bokeh})
    assert (message is None) == ok
    if not ok:
        assert message == (f"the explorer supports Panel >=1.8.0,<2, Bokeh >=3.7.1,<4; installed: Panel {panel}, "
                           f"Bokeh {bokeh}. Fix: {FIX}")
        with pytest.raises(compat.UnsupportedVersions, match="^the explorer supports"):
            compat.check({"panel": panel, "bokeh": bokeh})


def test_the_window_is_data_one_edit_changes_it(monkeypatch):
    monkeypatch.setitem(compat.SUPPORTED, "panel", ("1.9.0", "2"))
    assert "Panel >=1.9.0,<2" in compat.problem({"panel": "1.8.10", "bokeh": "3.8.2"})
    assert compat.spec("param") == "param>=2.1" and compat.spec("holoviews") == "holoviews>=1.19"


@pytest.fixture
def old(monkeypatch):
    monkeypatch.setattr(compat, "installed", lambda names=compat.CHECKED: {"panel": "1.6.3", "bokeh": "3.6.3"})
    monkeypatch.setattr(compat, "_ok", [])


def test_explorer_says_it_in_one_line(old):
    import rpam_explorer
    from rpam_explorer.explorer import Explorer

    for cls in (rpam_explorer.Explorer, Explorer):
        with pytest.raises(compat.UnsupportedVersions) as err:
            cls()
        assert str(err.value).endswith(FIX) and "Panel 1.6.3, Bokeh 3.6.3" in str(err.value)
        assert "\n" not in str(err.value)


@pytest.mark.parametrize("prefix", ["python -m app.serve", "rpam explore: error"])
def test_the_commands_stop_with_one_line_and_status_2(old, capsys, prefix):
    from rpam_explorer import serving

    with pytest.raises(SystemExit) as stop:
        serving.main(prefix=prefix)
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"{prefix}: the explorer supports") and FIX in err


def _widget_keywords_of_panel_19(tree):
    """(line, call, keyword) of every Panel widget made with ``label=`` or ``color=``: the
    keywords that came in Panel 1.9 (compat_versions.label / button_color give them)."""
    import ast

    found = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        f = node.func
        chain = []
        while isinstance(f, ast.Attribute):
            chain.append(f.attr)
            f = f.value
        if isinstance(f, ast.Name):
            chain.append(f.id)
        chain = chain[::-1]
        panel_widget = (chain[:2] == ["pn", "widgets"] and len(chain) == 3) or (chain[:1] == ["W"] and len(chain) == 2)
        if not panel_widget:
            continue
        for kw in node.keywords:
            if kw.arg in ("label", "color") and not (chain[-1] == "FileDownload" and kw.arg == "label"):
                found.append((node.lineno, ".".join(chain), kw.arg))
    return found


def test_no_widget_is_made_with_a_keyword_panel_18_lacks():
    """The explorer runs on Panel 1.8, whose widgets have no ``label`` and no ``color``
    (Button(label=...) was a TypeError there): every widget of app/ gets them through
    compat_versions (FileDownload's own ``label`` is in both)."""
    import ast
    from pathlib import Path

    app = Path(__file__).resolve().parents[2] / "app"
    found = {}
    for path in sorted(app.rglob("*.py")):
        hits = _widget_keywords_of_panel_19(ast.parse(path.read_text(), str(path)))
        if hits:
            found[str(path.relative_to(app))] = hits
    assert not found, found


def test_the_keyword_check_sees_a_panel_19_keyword():
    import ast

    code = "import panel as pn\nW = pn.widgets\nb = pn.widgets.Button(label='x')\nc = W.Toggle(color='primary')\n"
    assert [k for _, _, k in _widget_keywords_of_panel_19(ast.parse(code))] == ["label", "color"]
