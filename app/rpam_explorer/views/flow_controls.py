"""The flow controls: which loading path drives the models, and its parameters.

The flow selector is built with the session; the boxes of the flows other than the RPAM
field (and the table's file upload) are built the first time such a flow is chosen (most
sessions never leave the RPAM field, and each widget is Bokeh models of every session's
opening). A and ω are the RPAM field's boxes of the sidebar, shown only with that flow.

An uploaded table is written, as the bytes received, to a directory of this session's own
and handed to rpam by its path (``flow="table", flow_file=...``): rpam reads and checks it
(:func:`rpam.read_table`) and its messages name the first failing row. The app caps an upload
at :data:`UPLOAD_MAX_BYTES` in the browser (the dropper refuses a larger file before sending
it) and again here. Nothing here parses the file.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile

import panel as pn

from ..patches import panes
from ..patches.workarounds import no_debounce, one_message
from ..state import FLOW_SETTINGS
from .lazy_assets import DropperSlot
from .messages import message_pane
from .uploads import UPLOAD_MAX_BYTES, csv_dropper

#: Uploads kept per session (the last good view may still read an older one).
UPLOADS_KEPT = 3
#: The widgets of each flow's parameters (A and omega are the sidebar's).
FLOW_WIDGETS = ("gamma_dot", "rate", "angle", "gamma_amplitude", "shape")
#: The controls (and message panes) this module builds.
FLOW_CONTROLS = FLOW_WIDGETS + ("flow_file",)


def safe_name(name):
    """An uploaded file's name, reduced to a plain file name (letters, digits, ``._-``)."""
    base = os.path.basename(str(name or "").replace("\\", "/"))
    base = re.sub(r"[^A-Za-z0-9._-]+", "_", base).strip("._") or "table"
    return base[:80] if base.lower().endswith(".csv") else base[:76] + ".csv"


class FlowControls:
    """The flow selector of one session and, once a flow other than ``rpam`` is chosen,
    the boxes of its parameters and the table upload."""

    def __init__(self, state, widgets, messages, sl):
        self.state = state
        self._widgets = widgets  # the Controls' dicts, extended when the boxes are built
        self._messages = messages
        self._sl = sl
        widgets["flow"] = pn.widgets.Select.from_param(state.param.flow, css_classes=["rpam-flow"], **sl)
        self.area = None  # the boxes, once built (a Column placed by ``place``)
        self.place = None  # set by the sidebar: puts the area in its place once built
        self.built = False
        self.dropper = None
        self.upload = None  # the dropper's place (lazy_assets.DropperSlot): FilePond comes when shown
        self.upload_note = None
        self._dir = None
        self._uploads = []  # paths written, oldest first
        self._count = 0
        state.param.watch(self._on_flow, ["flow"])

    # --- building -------------------------------------------------------------------------
    def build(self):
        """The parameter boxes and the upload (once)."""
        if self.built:
            return
        self.built = True
        W, p, w, sl = pn.widgets, self.state.param, self._widgets, self._sl
        for name in ("gamma_dot", "rate", "angle", "gamma_amplitude"):
            w[name] = W.FloatInput.from_param(p[name], css_classes=[f"rpam-{name}"], **sl)
            no_debounce(w[name])
        w["shape"] = W.RadioButtonGroup.from_param(p.shape, css_classes=["rpam-shape"], **sl)
        mb = UPLOAD_MAX_BYTES / 1e6
        self.dropper = csv_dropper("rpam-upload", lambda name, data: self.receive(name, data), **sl)
        self.upload = DropperSlot(self.dropper)
        self.upload_note = panes.HTML(
            f"<p>CSV of L(t): <code>t_s,L11_per_s,L12_per_s,L21_per_s,L22_per_s</code> [s, 1/s], "
            f"t from 0 increasing, piecewise linear between rows; at most {mb:g} MB here "
            f"(<code>rpam solve --flow table</code> takes 50 MB).</p>",
            css_classes=["rpam-upload-note"], margin=(0, 10), width=sl.get("width", 300))
        self.file_text = panes.HTML("", css_classes=["rpam-flow-file"], margin=(0, 10))
        for c in FLOW_CONTROLS:
            self._messages[c] = message_pane(c)
        for name in FLOW_WIDGETS:
            one_message(w[name])
        m = self._messages
        self.area = pn.Column(w["gamma_amplitude"], m["gamma_amplitude"], w["gamma_dot"], m["gamma_dot"],
                              w["shape"], m["shape"], w["rate"], m["rate"], w["angle"], m["angle"],
                              self.upload_note, self.upload.panel, self.file_text, m["flow_file"], margin=0)
        self.show_for(self.state.flow)
        if self.place is not None:
            self.place(self.area)

    def show_for(self, flow):
        """Show the boxes of ``flow`` (and A, ω only for the RPAM field)."""
        uses = set(FLOW_SETTINGS.get(flow, ()))
        for name in ("A", "omega"):
            self._set_visible(self._widgets[name], name in uses)
        if not self.built:
            return
        for name in FLOW_WIDGETS:
            self._set_visible(self._widgets[name], name in uses)
        for obj in (self.upload_note, self.upload.panel, self.file_text):
            self._set_visible(obj, flow == "table")
        if flow == "table":
            self.upload.show()  # FilePond into the page only for the table flow
        self._set_visible(self.area, flow != "rpam")

    @staticmethod
    def _set_visible(obj, visible):
        if obj.visible != visible:
            obj.visible = visible

    def _on_flow(self, event):
        if event.new != "rpam":
            self.build()
        self.show_for(event.new)

    # --- the upload -------------------------------------------------------------------------
    def receive(self, name, data):
        """Keep an uploaded table (``data``: its bytes) and point the state at it; rpam checks
        it when the view is solved. Returns the path, or None (too large: a message)."""
        self.build()
        if len(data) > UPLOAD_MAX_BYTES:
            self.show_message(f"{safe_name(name)}: {len(data)} bytes is more than the {UPLOAD_MAX_BYTES / 1e6:g} MB "
                              "an upload may have here; the last good plots are kept")
            return None
        if self._dir is None:
            self._dir = tempfile.mkdtemp(prefix="rpam-session-")
        self._count += 1
        sub = os.path.join(self._dir, str(self._count))
        os.mkdir(sub)
        path = os.path.join(sub, safe_name(name))
        with open(path, "wb") as fh:
            fh.write(data)
        self._uploads.append(path)
        while len(self._uploads) > UPLOADS_KEPT:
            shutil.rmtree(os.path.dirname(self._uploads.pop(0)), ignore_errors=True)
        self.file_text.object = f"<p>Table: <code>{os.path.basename(path)}</code>, {len(data)} bytes</p>"
        self.state.param.update(flow="table", flow_file=path)
        return path

    def shown(self, text):
        """``text`` with this session's upload directory left out of the files it names
        (a user knows the file by the name it had)."""
        if self._dir is None or not text:
            return text
        return re.sub(re.escape(self._dir) + r"/\d+/", "", text)

    def show_message(self, text):
        pane = self._messages.get("flow_file")
        if pane is not None:
            pane.param.update(object=text, visible=True)

    def release(self):
        """The session's uploads removed (the session has closed)."""
        if self._dir is not None:
            shutil.rmtree(self._dir, ignore_errors=True)
            self._dir = None
        self._uploads = []
