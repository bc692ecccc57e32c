"""issue 32 item 2, a light page: FilePond (Panel's FileDropper's JS and CSS) is not in the
served page, only brought in by a dropper's slot when an upload is first shown
(views/lazy_assets.py); and the served static files' cache headers (serving/static.py): a
year for a versioned URL, else no-cache with an ETag."""

import re
import sys
from pathlib import Path
from urllib.parse import quote

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "app"))
pn = pytest.importorskip("panel")

from rpam_explorer.serving import static  # noqa: E402
from rpam_explorer.views import lazy_assets  # noqa: E402
from rpam_explorer.views.lazy_assets import DropperSlot, FilePondLoader, filepond_files  # noqa: E402
from rpam_explorer.views.uploads import csv_dropper  # noqa: E402

from .test_serve import get_with_headers, server  # noqa: E402,F401  (a served explorer, a raw GET)

PANEL_DIST = Path(pn.__file__).parent / "dist"
LOCAL = "static/extensions/panel/"


def _on_disk(url):
    """The file of Panel's dist folder a relative static URL names."""
    path = url.split("?", 1)[0]
    assert path.startswith(LOCAL), url
    return PANEL_DIST / path[len(LOCAL):]


def test_the_files_are_panels_bundled_copies_from_this_server_versioned():
    scripts, css = filepond_files(["pdf"])
    names = [u.split("?")[0].rsplit("/", 1)[-1] for u in scripts]
    assert "filepond.min.js" in names and "filepond-plugin-file-validate-type.js" in names
    assert "filepond-plugin-file-validate-size.js" in names
    assert "filepond-plugin-pdf-preview.min.js" in names
    assert not any("image-preview" in u for u in scripts + css)  # the 105 KB plugin left out
    assert any(u.split("?")[0].endswith("/filepond.css") for u in css)
    for url in scripts + css:
        assert "://" not in url and not url.startswith("/")  # this server's route, relative to the page
        assert url.endswith(f"?v={pn.__version__}"), url
        assert _on_disk(url).is_file(), url


def test_an_empty_previews_list_loads_both_preview_plugins():
    """Panel's model sends [] as nothing, and the browser's default registers both."""
    scripts, _ = filepond_files([])
    assert any("image-preview" in u for u in scripts) and any("pdf-preview" in u for u in scripts)


def test_the_explorers_droppers_ask_for_no_image_preview():
    from bokeh.document import Document

    dropper = csv_dropper("x", lambda name, data: None)
    model = dropper.get_root(Document())
    # what the browser gets: a value that differs from the model's default, so it is sent
    assert model.properties_with_values(include_defaults=False)["previews"] == ["pdf"]


def _slot():
    return DropperSlot(csv_dropper("rpam-test-upload", lambda name, data: None), lazy=True)


def test_a_slot_is_empty_until_shown_then_holds_the_loader():
    slot = _slot()
    assert list(slot.panel.objects) == [] and slot.status == "empty"
    slot.show()
    (loader,) = slot.panel.objects
    assert isinstance(loader, FilePondLoader) and slot.status == "loading"
    assert loader.scripts == filepond_files(slot.dropper.previews)[0]
    slot.show()  # once
    assert slot.panel.objects == [loader]


def test_the_dropper_takes_the_loaders_place_once_loaded():
    slot = _slot()
    slot.show()
    slot.loader.loaded = True  # what the page's script sets
    assert slot.panel.objects == [slot.dropper] and slot.status == "ready"
    slot.loader.failed = "late"  # nothing after it is in place
    assert slot.panel.objects == [slot.dropper]


def test_a_page_that_could_not_load_them_shows_one_line():
    slot = _slot()
    slot.show()
    slot.loader.failed = "static/x/filepond.min.js?v=1 did not load <b>"
    (pane,) = slot.panel.objects
    assert pane is not slot.dropper and slot.status == "failed"
    assert "could not be loaded" in pane.object and "filepond.min.js?v=1 did not load &lt;b&gt;" in pane.object
    slot.loader.loaded = True  # a late answer does not bring a dropper into a failed slot
    assert slot.panel.objects == [pane]


def test_outside_a_server_the_dropper_is_there_at_once():
    assert pn.state.curdoc is None and not lazy_assets.served()
    slot = DropperSlot(csv_dropper("x", lambda name, data: None))
    slot.show()
    assert slot.panel.objects == [slot.dropper] and slot.loader is None


def test_making_the_dropper_model_after_loading_logs_no_extension_warning(caplog):
    """Panel warns that the 'filedropper' extension was not loaded (the page was sent
    without it); the loader has loaded it, so the slot leaves that warning out."""
    import logging

    from bokeh.document import Document

    from panel.io.state import set_curdoc

    doc = Document()
    with set_curdoc(doc):
        pn.extension(notifications=False)  # the served session's list, without filedropper
        slot = _slot()
        root = slot.panel.get_root(doc)
        slot.show()
        with caplog.at_level(logging.WARNING):
            slot.loader.loaded = True
        assert root.children[0].__class__.__name__ == "FileDropper"
    assert not [r for r in caplog.records if "filedropper" in r.getMessage()]


# --- the static files' cache headers (serving/static.py), against the served explorer --------

def test_both_static_routes_get_bokehs_handler_with_the_headers():
    from bokeh.server.urls import toplevel_patterns

    bokeh = {p[0]: p for p in toplevel_patterns}
    icon, *got = static.patterns()
    assert icon[0] == static.ICON_ROUTE and re.fullmatch(icon[0], static.ICON_PATH)
    assert [p[0] for p in got] == list(static.STATIC_ROUTES)
    for route, handler, *rest in got:
        assert issubclass(handler, bokeh[route][1]) and issubclass(handler, static.CacheHeaders)
        assert [id(x) for x in rest] == [id(x) for x in bokeh[route][2:]]  # the same folders' dict


def test_the_icon_is_one_32_px_png_in_an_ico_that_decodes_to_the_drawn_pixels():
    """favicon.py round trip: the ICO's one entry points at a PNG whose header and inflated
    rows are the image pixels() draws (ring and dot, anti-aliased; transparent around)."""
    import struct
    import zlib

    from rpam_explorer.serving import favicon

    data = favicon.ICO
    assert len(data) < 1000  # Panel's: 15,406 bytes
    assert struct.unpack("<HHH", data[:6]) == (0, 1, 1)
    w, h, _, _, planes, bits, size, offset = struct.unpack("<BBBBHHII", data[6:22])
    assert (w, h, planes, bits, offset, offset + size) == (32, 32, 1, 32, 22, len(data))
    image = data[offset:]
    assert image[:8] == b"\x89PNG\r\n\x1a\n"
    chunks, at = {}, 8
    while at < len(image):
        (n,) = struct.unpack(">I", image[at:at + 4])
        kind, body = image[at + 4:at + 8], image[at + 8:at + 8 + n]
        (crc,) = struct.unpack(">I", image[at + 8 + n:at + 12 + n])
        assert crc == zlib.crc32(kind + body) & 0xFFFFFFFF, kind
        chunks[kind] = body
        at += 12 + n
    assert struct.unpack(">IIBBBBB", chunks[b"IHDR"]) == (32, 32, 8, 6, 0, 0, 0)
    raw = zlib.decompress(chunks[b"IDAT"])
    rows = [raw[k * 129:(k + 1) * 129] for k in range(32)]
    assert all(r[0] == 0 for r in rows)  # no filter
    drawn = favicon.pixels()
    assert [[tuple(r[1 + 4 * i:5 + 4 * i]) for i in range(32)] for r in rows] == drawn
    assert drawn[0][0] == drawn[16][16] == (0, 0, 0, 0)  # a corner and the centre: clear
    assert drawn[27][16][:3] == favicon.RING_RGB and drawn[27][16][3] == 255  # the ring's bottom
    assert drawn[5][16][:3] == favicon.DOT_RGB and drawn[5][16][3] == 255  # the dot over it
    assert favicon.ICO == favicon.ico(favicon.png(favicon.pixels()))  # the same bytes each time


@pytest.mark.server
def test_the_page_links_the_explorers_icon_with_its_hash_kept_a_year(server):
    """Panel's page linked ./favicon.ico, which Bokeh sends with no Cache-Control and no ETag
    (15 kB fetched twice a visit); the served page links the explorer's (static.py)."""
    from rpam_explorer.serving import favicon

    _, _, page = get(server.port, "/")
    links = re.findall(rb'<link rel="icon" href="([^"]+)"', page)
    assert links == [f"./rpam/favicon.ico?v={favicon.VERSION}".encode()], links
    status, head, body = get(server.port, links[0].decode()[1:])  # ./rpam/...: from the root
    assert status == 200 and body == favicon.ICO
    assert head.get("content-type") == "image/x-icon"
    assert head.get("cache-control") == "public, max-age=31536000, immutable"
    # without its hash, or with an old one: the same icon, revalidated (ETag, 304)
    for path in ("/rpam/favicon.ico", "/rpam/favicon.ico?v=0123456789abcdef"):
        status, head, body = get(server.port, path)
        assert status == 200 and body == favicon.ICO and head.get("cache-control") == "no-cache", path
        status, again, body = get(server.port, path, {"If-None-Match": head["etag"]})
        assert status == 304 and body == b"", path


def get(port, path, headers=None):
    return get_with_headers(port, quote(path, safe="/?=&%"), headers or {})


@pytest.mark.server
def test_the_page_names_no_filepond_file(server):
    status, _, page = get(server.port, "/")
    assert status == 200 and b"static/js/bokeh.min.js" in page
    assert b"filepond" not in page.lower()


@pytest.mark.server
def test_versioned_static_files_are_kept_a_year_and_the_others_revalidated(server):
    status, head, page = get(server.port, "/")
    assert status == 200 and head.get("cache-control") == "no-store"  # the page itself: Panel's
    refs = sorted(set(re.findall(rb'(?:src|href)="\.?/?(static/[^"]+\.(?:js|css)\?v=[^"]+)"', page)))
    panel_js = [r.decode() for r in refs if r.startswith(b"static/extensions/panel/panel.min.js?v=")]
    bokeh_js = [r.decode() for r in refs if r.startswith(b"static/js/bokeh.min.js?v=")]
    assert panel_js and bokeh_js, refs
    scripts, css = filepond_files(["pdf"])
    versioned = [panel_js[0],  # a content hash
                 f"static/extensions/panel/css/button.css?v={pn.__version__}",  # Panel's version
                 scripts[0], css[0]]  # what the lazy loader asks for
    for path in versioned:
        status, head, body = get(server.port, "/" + path)
        assert status == 200 and body, path
        assert head.get("cache-control") == "public, max-age=31536000, immutable", (path, head)
        assert "expires" in head
    # BokehJS, from the static route of Panel's application at / (static.py): tornado's 10 years
    status, head, _ = get(server.port, "/" + bokeh_js[0])
    assert status == 200 and int(re.search(r"max-age=(\d+)", head["cache-control"]).group(1)) >= 31536000
    # without a version: the same file, and one the page asks for as it is (Panel's module shim)
    from panel.models.esm import ReactiveESM

    shim = [u for u in ReactiveESM.__javascript__ if u.startswith("static/")]
    assert shim and "?" not in shim[0]
    for path in (panel_js[0].split("?")[0], scripts[0].split("?")[0], shim[0],
                 "static/extensions/panel/assets/arc_spinner.svg"):
        status, head, body = get(server.port, "/" + path)
        assert status == 200 and body, path
        assert head.get("cache-control") == "no-cache" and head.get("etag"), (path, head)
        assert "expires" not in head
        # asked again with its ETag: 304, nothing sent, still no-cache
        status, again, body = get(server.port, "/" + path, {"If-None-Match": head["etag"]})
        assert status == 304 and body == b"" and again.get("cache-control") == "no-cache", (path, again)
    # a file that is not there is still not there
    assert get(server.port, "/static/extensions/panel/nothing.js?v=1")[0] == 404
    assert "Traceback" not in server.log()
