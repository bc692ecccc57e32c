"""The message panes next to the controls: made the first time a control has a message.

A session opens with no message shown, and each pane made at opening is a Bokeh model of
every session (docs/deployment.md: the opening costs about a millisecond per model), so a
pane is made, and placed after its control, only when it is first needed.
"""

from __future__ import annotations

from ..patches import panes


def message_pane(c):
    """The message pane of control ``c`` (hidden while it has no text)."""
    return panes.Alert("", alert_type="danger", visible=False, margin=(0, 10),
                       css_classes=["rpam-message", f"rpam-msg-{c}"])


class Messages(dict):
    """The message panes made so far, by control; looking one up makes it (``make``)."""

    def __init__(self, make):
        super().__init__()
        self._make = make

    def __missing__(self, c):
        pane = self._make(c)
        self[c] = pane
        return pane
