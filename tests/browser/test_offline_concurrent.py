"""Many sessions opening at once still take every resource from this server (no CDN)."""

import pytest
from pagekit import READY

pytestmark = pytest.mark.browser


def test_sessions_opened_together_make_no_external_request(browser, server):
    local = (f"http://127.0.0.1:{server.port}", f"ws://127.0.0.1:{server.port}", "data:", "blob:")
    external, failed, contexts = [], [], []
    try:
        pages = []
        for _ in range(8):  # all eight sessions are created by the server at the same time
            ctx = browser.new_context()
            contexts.append(ctx)
            page = ctx.new_page()
            page.on("request", lambda r: r.url.startswith(local) or external.append(r.url))
            page.on("requestfailed", lambda r: failed.append(r.url))
            page.goto(server.url, wait_until="commit")
            pages.append(page)
        for page in pages:
            page.wait_for_function(READY, timeout=120_000)
            page.wait_for_timeout(200)
    finally:
        for ctx in contexts:
            ctx.close()
    assert external == [] and failed == []
