"""The flows in the served explorer: a link that names a flow and its parameters draws
rpam's solution under that flow; a table of L(t) uploaded in the page is solved (the strain
path is the table's); a bad table gives rpam's one-line message and keeps the last good
plots; a file over the upload cap is refused in the browser, before it is sent."""

from __future__ import annotations

import numpy as np
import pytest
from playwright.sync_api import expect

import rpam
from pagekit import data, drawn, open_page, texts, url_params, ys

pytestmark = pytest.mark.browser

HEADER = "t_s,L11_per_s,L12_per_s,L21_per_s,L22_per_s\n"


def _table(rows):
    return (HEADER + "\n".join(",".join(repr(float(v)) for v in r) for r in rows) + "\n").encode()


def _upload(page, name, payload):
    page.locator(".rpam-upload input[type=file]").first.set_input_files(
        files=[{"name": name, "mimeType": "text/csv", "buffer": payload}])


def test_a_link_names_the_flow_and_its_parameters(page, server):
    watch = open_page(page, server, "?flow=pure-shear&rate=0.02&angle=15&models=double-shearing,coaxial")
    want = rpam.explore(["double-shearing", "coaxial"], flow="pure-shear", rate=0.02, angle=15.0, phi=35.0)
    got = ys(page, "theta-double-shearing")
    r = want.result("double-shearing")
    assert np.allclose(got, drawn(r.theta_D, r.theta_T)[1], atol=1e-9, equal_nan=True)
    assert np.allclose(data(page, "strain-E")["x"], want.flow.E_alpha, atol=1e-12)
    p = url_params(page)
    assert p["flow"] == "pure-shear" and float(p["rate"]) == 0.02 and float(p["angle"]) == 15.0
    # the RPAM field's boxes are folded away; the pure-shear ones are shown
    expect(page.locator(".rpam-rate input").first).to_be_visible()
    expect(page.locator(".rpam-A input").first).to_be_hidden()
    assert not watch.external() and not watch.errors


def test_an_uploaded_table_is_solved_and_a_bad_one_keeps_the_last_plots(page, server):
    watch = open_page(page, server, "?models=double-shearing,coaxial&t_end=10")
    page.locator(".rpam-flow select").first.select_option(label="Table of L(t) (a CSV file)")
    # no table yet: rpam's message under the flow, the RPAM plots kept
    expect(page.locator(".rpam-msg-flow_file").first).to_be_visible(timeout=15000)
    t = np.linspace(0.0, 10.0, 51)
    rows = [(tk, 0.0, 0.05, 0.0, 0.0) for tk in t]  # simple shear at 0.05 1/s
    _upload(page, "shear.csv", _table(rows))
    want = rpam.explore(["double-shearing", "coaxial"], flow="simple-shear", gamma_dot=0.05, t_end=10.0)
    page.wait_for_function(
        "(v) => { const m = Bokeh.documents[0].get_model_by_name('strain-E');"
        " return Math.abs(m.data.y[m.data.y.length - 1] - v) < 1e-9; }",
        arg=float(want.flow.E_beta[-1]), timeout=20000)
    good = ys(page, "theta-double-shearing")
    r = want.result("double-shearing")
    assert np.allclose(good, drawn(r.theta_D, r.theta_T)[1], atol=1e-7)
    expect(page.locator(".rpam-msg-flow_file").first).to_be_hidden()
    # a NaN in row 3: one line naming the row; the plots stay as they were
    bad = [r for r in rows]
    bad[2] = (bad[2][0], float("nan"), 0.05, 0.0, 0.0)
    _upload(page, "bad.csv", _table(bad))
    msg = page.locator(".rpam-msg-flow_file").first
    expect(msg).to_contain_text("row 3", timeout=15000)
    text = " ".join(texts(msg))
    assert "bad.csv" in text and "finite numbers" in text and "rpam-session" not in text
    assert np.array_equal(ys(page, "theta-double-shearing"), good)
    # over the cap (5 MB): refused in the browser, nothing sent, nothing changed
    sent = []
    page.on("websocket", lambda ws: ws.on("framesent", lambda p: sent.append(len(p))))
    _upload(page, "huge.csv", b"#" * (6 * 10**6))
    expect(page.locator(".rpam-upload").first).to_contain_text("too large", timeout=10000)
    page.wait_for_timeout(500)
    assert sum(sent) < 10**6
    assert np.array_equal(ys(page, "theta-double-shearing"), good)
    assert not watch.external() and not watch.errors
