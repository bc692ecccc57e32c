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
