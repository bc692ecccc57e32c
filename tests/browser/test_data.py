"""The data tab in the served explorer: an `rpam solve` CSV with seeded noise uploaded in
the page is drawn on the explorer's plots (rpam's Measured arrays), "Fit" prints rpam's
estimate of h, and "Use these values" moves the explorer's h slider to it."""

from __future__ import annotations

import time

import numpy as np
import pytest
from playwright.sync_api import expect

import rpam
from pagekit import data, open_page, texts, widget_value

pytestmark = pytest.mark.browser

H_TRUE = 3.0


def _noisy_csv():
    lines = rpam.solve("revised-double-shearing", phi=35.0, h=H_TRUE, n_points=201).to_csv().splitlines()
    k = next(j for j, line in enumerate(lines) if line.startswith("t_s"))
    c = lines[k].split(",").index("theta_T_deg")
    g = np.random.default_rng(7)
    rows = []
    for line in lines[k + 1:]:
        f = line.split(",")
        f[c] = repr(float(f[c]) + float(g.normal(0.0, 1.0)))
        rows.append(",".join(f))
    return ("\n".join(lines[:k + 1] + rows) + "\n").encode()


def test_upload_fit_and_use_the_values(page, server):
    payload = _noisy_csv()
    want = rpam.read_measured(payload, name="noisy.csv")
    fit = rpam.fit(want, "revised-double-shearing", free=["h"])
    watch = open_page(page, server)
    h_before = widget_value(page, "rpam-h")
    page.get_by_text("Data", exact=True).first.click()
    dropper = page.locator(".rpam-data-upload input[type=file]").first
    dropper.wait_for(state="attached", timeout=20000)
    dropper.set_input_files(files=[{"name": "noisy.csv", "mimeType": "text/csv", "buffer": payload}])
    expect(page.locator(".rpam-data-info").first).to_contain_text("201 points", timeout=20000)
    # the points on the explorer's plots are rpam's Measured arrays
    page.wait_for_function("() => { const m = Bokeh.documents[0].get_model_by_name('theta-data');"
                           " return !!m && m.data.x.length === 201; }", timeout=10000)
    th = data(page, "theta-data")
    assert np.allclose(th["x"], want.theta_D, atol=1e-9) and np.allclose(th["y"], want.theta_T, atol=1e-9)
    assert np.allclose(data(page, "i-data")["y"], want.i, atol=1e-9)
    page.locator(".rpam-fit button").first.click()
    result = page.locator(".rpam-fit-result").first
    expect(result).to_contain_text(fit.estimate_text("h"), timeout=20000)
    text = texts(result)[0]
    assert fit.interval_text("h") in text and "converged: yes" in text
    page.locator(".rpam-fit-use button").first.click()
    expect(page.locator(".rpam-fit-applied").first).to_contain_text("Moved in the explorer", timeout=20000)
    page.get_by_text("Explorer", exact=True).first.click()
    deadline = time.monotonic() + 10
    while abs(widget_value(page, "rpam-h") - fit.estimates["h"]) > 0.01 and time.monotonic() < deadline:
        page.wait_for_timeout(100)
    assert widget_value(page, "rpam-h") == pytest.approx(fit.estimates["h"], abs=0.01)
    assert abs(widget_value(page, "rpam-h") - h_before) > 0.5
    assert not watch.external() and not watch.errors
