"""The Data and Element tabs in the phone and tablet layouts (issue 32 item 1): the Data tab's
columns one under another as wide as the screen (up to a width still easy to read), the
Element's square small enough for a phone; back to their fixed widths in the full layout.
(tests/browser/test_phone.py measures them in Chromium at 390x844, 844x390 and 820x1180.)"""

import pytest

pytest.importorskip("panel")
from rpam_explorer import Explorer  # noqa: E402
from rpam_explorer.views.data import DataView  # noqa: E402
from rpam_explorer.views.element import PHONE_SQUARE, SQUARE  # noqa: E402


def _data(layout):
    ex = Explorer({"layout": [layout]})
    ex.__panel__()
    return ex, ex.build("data")


@pytest.mark.parametrize("layout", ["phone", "tablet"])
def test_the_data_tab_is_one_column_as_wide_as_the_screen(layout):
    ex, d = _data(layout)
    page = d.panel()
    assert [type(o).__name__ for o in page.objects] == ["Column"] * 3  # one under another
    for obj in (*d._columns, d._intro, d.note, *d._controls()):
        assert obj.width is None and obj.sizing_mode == "stretch_width"
        assert obj.max_width == DataView.COMPACT_MAX
    ex.state.layout = "full"  # the columns side by side again, at their widths
    (row,) = page.objects
    assert list(row.objects) == list(d._columns)
    assert [c.width for c in d._columns] == [360, 460, None] and d.dropper.width == 320
    assert d._intro.width == 340 and d.fit_button.width == 320 and d.fit_button.max_width is None
    ex.state.layout = layout
    assert list(page.objects) == list(d._columns)


def test_the_element_square_fits_a_phone():
    ex = Explorer({"layout": ["phone"]})
    ex.__panel__()
    ex._tabs.active = 1
    fig = ex.element.figures.element
    assert fig.width == fig.height == PHONE_SQUARE <= 360  # a 360 px phone, 390 px high sideways
    ex.state.layout = "tablet"
    assert fig.width == fig.height == SQUARE
    ex.state.layout = "phone"
    assert fig.width == fig.height == PHONE_SQUARE
