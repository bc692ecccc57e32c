"""A guided tour walked to its end in the served explorer: each step's text and rpam's
checked claim appear, and the plots follow the step's settings."""

from __future__ import annotations

import pytest
from playwright.sync_api import expect

import rpam
from pagekit import open_page, texts, url_params

pytestmark = pytest.mark.browser


def test_walk_the_fig2b_tour_to_its_end(page, server):
    watch = open_page(page, server)
    page.locator(".rpam-tour-button button").first.click()
    page.locator(".rpam-tour-pick select").first.wait_for(state="visible", timeout=15000)
    tour = rpam.get_tour("fig2b")
    page.locator(".rpam-tour-pick select").first.select_option(
        label=f"{tour.figure}: {tour.title}")
    text = page.locator(".rpam-tour-text").first
    for k, step in enumerate(tour.steps):
        expect(text).to_contain_text(f"step {k + 1} of {len(tour.steps)}", timeout=20000)
        shown = texts(page.locator(".rpam-tour-text"))[0]
        assert step.title in shown and "✓ holds" in shown
        assert rpam.evaluate(step).text in shown
        settings = rpam.step_parameters(step)
        page.wait_for_function("(n) => new URLSearchParams(location.search).get('family') === n",
                               arg=settings["family"] or "none", timeout=15000)
        assert watch.errors == [], (k, step.title, watch.errors)
        if k < len(tour.steps) - 1:
            page.locator(".rpam-tour-next button").first.click()
    assert page.locator(".rpam-tour-next button").first.is_disabled()
    q = url_params(page)
    assert float(q["phi"]) == rpam.step_parameters(tour.steps[-1])["phi"]
    assert watch.errors == [] and watch.external() == []
