"""Reliability of the served explorer in headless Chromium (issue 6): sessions are isolated,
down to their CSV downloads; a failing callback in one session is answered in that session
only; a client that leaves in the middle of an update leaves the server serving."""

from __future__ import annotations

import urllib.request
from urllib.parse import urlencode

import numpy as np
import pytest

import rpam
from conftest import served  # tests/browser/conftest.py's server helpers (served.py)
from pagekit import data, drawn, open_page, set_number, texts, wait_changed, widget_value, ys


def _drawn_theta(phi):
    """Spencer's theta_T at ``phi`` as the plot draws it (rpam's curve thinned for display)."""
    r = rpam.solve("double-shearing", phi=phi)
    return drawn(r.theta_D, r.theta_T)[1]

pytestmark = pytest.mark.browser

FAULT_EXPLORE, FAULT_PUBLISH = 13.5, 14.5


def download_csv(page, path):
    with page.expect_download() as dl:
        page.locator(".rpam-download").first.click()
    dl.value.save_as(path)
    return path.read_text()


def liveness(server):
    with urllib.request.urlopen(server.url + "liveness", timeout=10) as r:
        return r.status


def test_two_sessions_download_only_their_own_parameters_and_curves(browser, server, artifacts):
    ctx_a = browser.new_context(accept_downloads=True, viewport={"width": 1500, "height": 1100})
    ctx_b = browser.new_context(accept_downloads=True, viewport={"width": 1500, "height": 1100})
    try:
        a, b = ctx_a.new_page(), ctx_b.new_page()
        open_page(a, server)
        open_page(b, server, "?" + urlencode({"theta0": "60", "A": "0.2"}))
        before = ys(a, "theta-double-shearing")
        set_number(a, "rpam-phi", 25)
        wait_changed(a, "theta-double-shearing", before)
        set_number(a, "rpam-theta0", 30)
        a.wait_for_function("() => location.search.includes('theta0=30.0')")
        b.wait_for_function("() => location.search.includes('theta0=60.0')")
        text_a = download_csv(a, artifacts / "isolation-a.csv")
        text_b = download_csv(b, artifacts / "isolation-b.csv")
        # each file is exactly rpam.solve for its own session's settings ...
        exp_a = rpam.solve("double-shearing", phi=25.0, theta0=30.0)
        exp_b = rpam.solve("double-shearing", phi=35.0, theta0=60.0, A=0.2)
        assert text_a == exp_a.to_csv()
        assert text_b == exp_b.to_csv()
        meta_a, cols_a = rpam.read_csv(text_a)
        meta_b, cols_b = rpam.read_csv(text_b)
        assert not np.array_equal(cols_a["theta_T_deg"], cols_b["theta_T_deg"])
        # ... and a hostile link and an invalid entry in b leave a alone
        shown_a = ys(a, "theta-double-shearing")
        b.goto(server.url + "?" + urlencode({"phi": "nan", "A": "1e999", "zzz": "<b>x</b>"}))
        b.locator(".rpam-message:visible").first.wait_for(timeout=30000)
        set_number(b, "rpam-phi", -40)
        b.locator(".rpam-msg-phi:visible").wait_for(timeout=10000)
        a.wait_for_timeout(500)
        assert np.array_equal(ys(a, "theta-double-shearing"), shown_a)
        assert widget_value(a, "rpam-phi") == 25.0 and widget_value(a, "rpam-theta0") == 30.0
        assert a.locator(".rpam-message:visible").count() == 0
        assert download_csv(a, artifacts / "isolation-a2.csv") == text_a
    finally:
        ctx_a.close()
        ctx_b.close()


@pytest.fixture(scope="module")
def fault_server():
    """The explorer with the RPAM_FAULT_INJECT test hook: a session whose φ is 13.5° fails
    inside the solve, one whose φ is 14.5° fails after it, in Panel's callback machinery."""
    s = served.start_server(env={"RPAM_FAULT_INJECT": f"explore:{FAULT_EXPLORE},publish:{FAULT_PUBLISH}"})
    yield s
    served.stop_server(s)


@pytest.mark.parametrize("phi, words", [(FAULT_EXPLORE, "Could not compute this view"),
                                        (FAULT_PUBLISH, "Something went wrong with this change")])
def test_a_failing_callback_is_answered_in_its_session_only(browser, fault_server, phi, words):
    a, b = browser.new_page(), browser.new_page()
    try:
        open_page(a, fault_server)
        watch_b = open_page(b, fault_server)
        shown_a = ys(a, "theta-double-shearing")
        set_number(a, "rpam-phi", phi)
        msg = a.locator(".rpam-msg-other:visible")
        msg.wait_for(timeout=15000)
        text = texts(msg)[0]
        assert words in text and "InjectedFault" in text and "last good plots are kept" in text
        assert np.array_equal(ys(a, "theta-double-shearing"), shown_a)  # the last good plot
        # the other session saw nothing and goes on working
        assert b.locator(".rpam-message:visible").count() == 0
        before = ys(b, "theta-double-shearing")
        set_number(b, "rpam-phi", 25)
        wait_changed(b, "theta-double-shearing", before)
        assert np.array_equal(ys(b, "theta-double-shearing"), _drawn_theta(25.0))
        assert b.locator(".rpam-message:visible").count() == 0 and not watch_b.errors
        # and so does the failed one, at the next change
        set_number(a, "rpam-phi", 30)
        wait_changed(a, "theta-double-shearing", shown_a)
        a.locator(".rpam-msg-other").first.wait_for(state="hidden", timeout=10000)
        assert np.array_equal(ys(a, "theta-double-shearing"), _drawn_theta(30.0))
        assert liveness(fault_server) == 200
        assert "InjectedFault" in fault_server.log()  # the traceback is in the server's log
    finally:
        a.close()
        b.close()


def test_a_client_leaving_mid_update_leaves_the_server_serving(browser, server):
    heavy = "?" + urlencode({"models": "revised-double-shearing", "family": "h",
                             "values": ",".join(str(0.5 + 0.5 * k) for k in range(12)),
                             "method": "euler", "dt": "2e-05"})
    log_before = len(server.log())
    for phi in (30, 31, 32):
        ctx = browser.new_context()
        page = ctx.new_page()
        open_page(page, server, heavy)
        set_number(page, "rpam-phi", phi)  # about 1.2e7 Euler steps and 12 curves to send
        ctx.close()  # gone before the update arrives
    # a new session opens and updates at once, and nothing failed on the server
    page = browser.new_page()
    try:
        open_page(page, server)
        before = ys(page, "theta-double-shearing")
        set_number(page, "rpam-phi", 20)
        wait_changed(page, "theta-double-shearing", before)
        assert data(page, "theta-double-shearing")["ys"][0] == pytest.approx(
            list(_drawn_theta(20.0)), abs=0)
    finally:
        page.close()
    assert liveness(server) == 200
    new_log = server.log()[log_before:]
    assert "Traceback" not in new_log and "ERROR" not in new_log, new_log[-3000:]
