"""What arrived in a Panel FileDropper (the table upload of flow_controls.py, the measured
data of data_view.py).

The dropper's ``value`` holds every file dropped that the page has not removed, and with
``multiple=False`` a new file does not always remove the one before (seen in Chromium: both
names in the value after the second drop), so "the first item" is not the new file. The
file that arrived at an event is the one whose content object was not in the value at the
event before; text files come as text, and are handed on as their UTF-8 bytes.
"""

from __future__ import annotations


def arrived(before, files):
    """(name, bytes) of the file that is new in ``files`` (the dropper's value now) against
    ``before`` (its value at the last event), or None (a file was only removed)."""
    new = [(n, d) for n, d in files.items() if before.get(n) is not d]
    if not new:
        return None
    name, data = new[-1]
    return name, data.encode("utf-8") if isinstance(data, str) else data


#: Largest upload of a CSV into the explorer [bytes]: 5 MB, about 10**5 rows (the CLI's caps,
#: for files on disk, are rpam's 50 MB; an upload crosses the websocket).
UPLOAD_MAX_BYTES = 5 * 10**6


def csv_dropper(css_class, on_file, **kw):
    """A FileDropper for one CSV of at most :data:`UPLOAD_MAX_BYTES` (refused in the browser
    before it is sent; sent in 1 MB chunks), calling ``on_file(name, data)`` with the file
    that arrived (:func:`arrived`).

    No image preview, so that a page does not load its 105 KB plugin (lazy_assets.py): the
    previews are ``["pdf"]``, not ``[]``, since Panel's FileDropper model has the default
    ``[]`` in Python and ``["image", "pdf"]`` in the browser, so an empty list is not sent
    (Bokeh sends only what differs from the Python default) and the browser would register
    both plugins. The PDF one (2.5 KB) acts only on PDF files, which this dropper refuses."""
    import panel as pn

    dropper = pn.widgets.FileDropper(accepted_filetypes=[".csv", "text/csv", "text/plain"], multiple=False,
                                     max_file_size=f"{UPLOAD_MAX_BYTES / 1e6:g}MB", chunk_size=10**6,
                                     layout="compact", previews=["pdf"], css_classes=[css_class], **kw)
    seen = {}

    def changed(event):
        files = dict(event.new or {})
        got = arrived(seen, files)
        seen.clear()
        seen.update(files)
        if got is not None:
            on_file(*got)

    dropper.param.watch(changed, "value")
    return dropper
