"""issue 32 item 2, in the served explorer: a first visit of the Explorer tab asks for no
FilePond file (views/lazy_assets.py); opening the Data tab brings them from this server, and
its upload takes a CSV; the table flow's upload then loads nothing again; a page where they
cannot load shows one line in place of the upload, with no error in the page."""

from __future__ import annotations

import pytest
from playwright.sync_api import expect

from pagekit import open_page, texts

pytestmark = pytest.mark.browser

CSV = b"t_s,theta_T_deg\n0,0\n1,1\n2,2\n"


def _filepond(watch):
    return [u for u in watch.requests if "filepond" in u.lower()]


def test_filepond_comes_with_the_data_tab_only(page, server):
    watch = open_page(page, server)
    page.wait_for_timeout(1000)  # the page quiet: nothing asked for later either
    assert _filepond(watch) == []
    page.get_by_text("Data", exact=True).first.click()
    dropper = page.locator(".rpam-data-upload input[type=file]").first
    dropper.wait_for(state="attached", timeout=20000)
    asked = _filepond(watch)
    assert any("/filepond.min.js?v=" in u for u in asked), asked
    assert not any("image-preview.js" in u for u in asked), asked  # the explorer's droppers have none
    assert all(u.startswith(server.url + "static/extensions/panel/bundled/filedropper/") for u in asked), asked
    assert page.evaluate("() => typeof window.FilePond") == "object"
    dropper.set_input_files(files=[{"name": "x.csv", "mimeType": "text/csv", "buffer": CSV}])
    expect(page.locator(".rpam-data-info").first).to_contain_text("3 points", timeout=20000)
    # the table flow's upload: FilePond is in the page already, no file asked for again
    n = len(_filepond(watch))
    scripts = [u for u in asked if u.split("?")[0].endswith(".js")]
    page.get_by_text("Explorer", exact=True).first.click()
    page.locator(".rpam-flow select").first.select_option(label="Table of L(t) (a CSV file)")
    page.locator(".rpam-upload input[type=file]").first.wait_for(state="attached", timeout=20000)
    again = _filepond(watch)[n:]
    assert not [u for u in again if u in scripts], again
    assert not watch.external() and not watch.errors and not watch.failed


def test_a_page_that_cannot_load_filepond_says_so_in_place_of_the_upload(page, server):
    page.route("**/filepond.min.js*", lambda route: route.abort())
    watch = open_page(page, server)
    page.get_by_text("Data", exact=True).first.click()
    line = page.locator(".rpam-upload-failed").first
    expect(line).to_be_visible(timeout=20000)
    text = " ".join(texts(line))
    assert "could not be loaded" in text and "filepond.min.js" in text and "reload the page" in text
    assert page.locator(".rpam-data-upload").count() == 0  # no broken dropper
    # the rest of the tab works: a shipped DEM run loads
    page.locator(".rpam-dataset-load button").first.click()
    expect(page.locator(".rpam-data-info").first).to_contain_text("points", timeout=20000)
    assert not watch.errors
