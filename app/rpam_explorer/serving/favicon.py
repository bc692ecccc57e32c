"""The explorer's icon for the browser's tab: a strain circle and its point, 32x32 px, made
here (a few hundred bytes) instead of Panel's (15.4 kB, three bitmaps, uncompressed).

Panel's page links ``./favicon.ico``, which Bokeh answers with no Cache-Control, so the
browser fetched it twice on a first visit and again on every later one: 31 kB a student,
more than every style sheet of the page together. The served explorer's page links
:data:`ICO` instead, from a route of its own with this content hash (:data:`VERSION`), kept a
year (static.py): one PNG image in an ICO container (the form every browser reads since
Internet Explorer 11).

The image is drawn below from its geometry (the circle of the strain plot's E circle, in the
plots' blue, and the current point in their vermillion); it is the same bytes every time
(``zlib`` at a fixed level, no time stamp).
"""

from __future__ import annotations

import hashlib
import struct
import zlib

SIZE = 32  # px
#: (centre x, centre y, radius, half width of the ring) [px] and its colour (the plots' blue)
RING = (16.0, 16.5, 11.0, 1.75)
RING_RGB = (0x00, 0x72, 0xB2)
#: the point on the circle (centre x, centre y, radius) [px], the plots' vermillion
DOT = (16.0, 5.5, 3.6)
DOT_RGB = (0xD5, 0x5E, 0x00)
#: samples per pixel along each axis (anti-aliasing: the share of a pixel's samples inside)
SUB = 4


def _coverage(inside, px, py):
    """The share of pixel (px, py)'s SUB x SUB sample points for which ``inside(x, y)`` holds."""
    hits = 0
    for j in range(SUB):
        for i in range(SUB):
            if inside(px + (i + 0.5) / SUB, py + (j + 0.5) / SUB):
                hits += 1
    return hits / (SUB * SUB)


def _in_ring(x, y):
    cx, cy, r, w = RING
    d = ((x - cx) ** 2 + (y - cy) ** 2) ** 0.5
    return abs(d - r) <= w


def _in_dot(x, y):
    cx, cy, r = DOT
    return (x - cx) ** 2 + (y - cy) ** 2 <= r * r


def pixels():
    """The image's rows, top first, each SIZE (r, g, b, a) tuples (the dot over the ring)."""
    rows = []
    for py in range(SIZE):
        row = []
        for px in range(SIZE):
            dot = _coverage(_in_dot, px, py)
            ring = _coverage(_in_ring, px, py)
            # the dot drawn over the ring ("over" compositing of two straight-alpha colours)
            alpha = dot + ring * (1 - dot)
            if alpha == 0:
                row.append((0, 0, 0, 0))
                continue
            rgb = tuple(round((d * dot + r * ring * (1 - dot)) / alpha) for d, r in zip(DOT_RGB, RING_RGB))
            row.append((*rgb, round(255 * alpha)))
        rows.append(row)
    return rows


def _chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def png(rows):
    """PNG bytes of RGBA ``rows`` (8 bits a channel, no filter)."""
    height, width = len(rows), len(rows[0])
    raw = b"".join(b"\x00" + bytes(v for p in row for v in p) for row in rows)
    header = struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)  # 8-bit RGBA
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", header) + _chunk(b"IDAT", zlib.compress(raw, 9))
            + _chunk(b"IEND", b""))


def ico(image, size=SIZE):
    """An ICO file holding the one PNG ``image`` of ``size`` x ``size`` px."""
    header = struct.pack("<HHH", 0, 1, 1)  # reserved, type 1 (icon), one image
    entry = struct.pack("<BBBBHHII", size % 256, size % 256, 0, 0, 1, 32, len(image), 6 + 16)
    return header + entry + image


#: The icon the served explorer's page links (static.ICON_PATH).
ICO = ico(png(pixels()))
#: Its content hash, the version in its URL (static.icon_url).
VERSION = hashlib.sha256(ICO).hexdigest()[:16]
