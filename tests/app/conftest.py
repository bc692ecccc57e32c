"""The explorer's tests' fixtures. (Panel is imported by the tests, not here: imported while
pytest sets up, before its log capture, Bokeh's logger would stop passing records on.)"""

import pytest


@pytest.fixture
def ex():
    pytest.importorskip("panel")
    from rpam_explorer import Explorer

    return Explorer()
