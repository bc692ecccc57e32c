"""A small thread-safe store of the last few immutable results, by exact key.

Used where a result depends only on its inputs and is read-only: a flow's samples over a
time grid (rpam._solving.solve), a flow's deformation gradient F(t) (rpam._analysis.element) and a parsed
table of L(t) (rpam._solving.flows). The oldest entry goes when more than ``size`` are kept.
"""

from __future__ import annotations

import threading
from collections import OrderedDict


class Kept:
    """The last ``size`` values put, by key (least recently used first out)."""

    def __init__(self, size):
        self.size = int(size)
        self._items = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key):
        """The value kept under ``key`` (now the most recently used), or None."""
        with self._lock:
            hit = self._items.get(key)
            if hit is not None:
                self._items.move_to_end(key)
            return hit

    def put(self, key, value):
        """Keep ``value`` under ``key``, dropping the oldest beyond ``size``; returns it."""
        with self._lock:
            self._items[key] = value
            self._items.move_to_end(key)
            while len(self._items) > self.size:
                self._items.popitem(last=False)
        return value

    def __len__(self):
        return len(self._items)

    def clear(self):
        with self._lock:
            self._items.clear()
