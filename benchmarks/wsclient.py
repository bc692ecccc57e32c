"""A session of the served explorer without a browser: the Bokeh server protocol over one
websocket, for load tests (benchmarks/load.py --light). Never used by the app.

It does what the page's BokehJS does for a slider change, and nothing it does for drawing:
GET the page (the server creates the session and runs the app), open ``/ws`` with the
session's token, pull the document, announce ``document_ready`` (as the page does once it
has rendered), then for each change send the φ slider's new value as a PATCH-DOC and wait
for the server's PATCH-DOC carrying the new θ_T data. The time is taken from sending the
value to having received the whole reply (its binary buffers included): the server's share
of a change, with no paint. Traffic to 127.0.0.1 only; every wait is bounded.
"""

from __future__ import annotations

import asyncio
import json
import re
import time
import urllib.request
import uuid

from tornado.httpclient import HTTPRequest
from tornado.websocket import websocket_connect

TOKEN = re.compile(r'"token":"([^"]+)"')


def _walk(x):
    """Every dict in a nested JSON value."""
    if isinstance(x, dict):
        yield x
        for v in x.values():
            yield from _walk(v)
    elif isinstance(x, list):
        for v in x:
            yield from _walk(v)


def find_models(doc):
    """(slider id, theta_T source id) in a pulled document: the φ slider (0.5..90) and the
    source named theta-double-shearing."""
    slider = source = None
    for d in _walk(doc):
        if d.get("type") != "object" or "id" not in d:
            continue
        a = d.get("attributes", {})
        if d.get("name") == "Slider" and a.get("start") == 0.5 and a.get("end") == 90:
            slider = d["id"]
        if a.get("name") == "theta-double-shearing":
            source = d["id"]
    if slider is None or source is None:
        raise RuntimeError("the explorer's phi slider or theta source is not in the document")
    return slider, source


class Session:
    """One explorer session over the Bokeh protocol."""

    def __init__(self, base_url, timeout=60.0, local_address=None):
        # the local address the connections leave from (127.0.0.k on loopback), so that a
        # proxy that hashes the client address spreads a class over its servers
        self.base, self.timeout, self.local_address = base_url.rstrip("/") + "/", timeout, local_address
        self.ws = None
        self.slider = self.source = None

    async def _send(self, msgtype, content):
        header = {"msgid": uuid.uuid4().hex, "msgtype": msgtype}
        for frame in (json.dumps(header), "{}", json.dumps(content)):
            await self.ws.write_message(frame)
        return header["msgid"]

    async def _read(self):
        """One whole message: (header, content); its buffers are read and dropped."""
        frames = []
        for _ in range(3):
            f = await asyncio.wait_for(self.ws.read_message(), self.timeout)
            if f is None:
                raise ConnectionError("the server closed the websocket")
            frames.append(f)
        header, content = json.loads(frames[0]), frames[2]
        for _ in range(2 * int(header.get("num_buffers", 0))):
            if await asyncio.wait_for(self.ws.read_message(), self.timeout) is None:
                raise ConnectionError("the server closed the websocket")
        return header, content

    async def open(self):
        loop = asyncio.get_running_loop()

        def page():
            with urllib.request.urlopen(self.base, timeout=self.timeout) as r:
                return r.read().decode()

        await self.connect(await loop.run_in_executor(None, page))

    async def connect(self, html):
        """Given the page's HTML (which holds the session's token): open the websocket,
        pull the document, announce document_ready. Returns the pulled document."""
        token = TOKEN.search(html).group(1)
        url = "ws" + self.base[4:] + "ws"
        req = HTTPRequest(url, headers={"Origin": self.base.rstrip("/")},
                          request_timeout=self.timeout, network_interface=self.local_address)
        self.ws = await websocket_connect(req, subprotocols=["bokeh", token])
        # as a browser does: each message is three or more small frames, which Nagle's
        # algorithm would hold back until the server's delayed ACK (~40 ms on loopback)
        self.ws.protocol.stream.set_nodelay(True)
        header, _ = await self._read()
        if header["msgtype"] != "ACK":
            raise RuntimeError(f"expected ACK, got {header['msgtype']}")
        await self._send("PULL-DOC-REQ", {})
        while True:
            header, content = await self._read()
            if header["msgtype"] == "PULL-DOC-REPLY":
                break
        doc = json.loads(content)["doc"]
        self.slider, self.source = find_models(doc)
        self.doc_bytes = len(content)
        ready = {"kind": "MessageSent", "msg_type": "bokeh_event",
                 "msg_data": {"type": "event", "name": "document_ready", "values": {"type": "map"}}}
        await self._send("PATCH-DOC", {"events": [ready]})
        return doc

    async def change(self, phi):
        """Set φ [deg]; the time [ms] until the new θ_T data has arrived (NaN on timeout)."""
        t0 = time.perf_counter()
        await self._send("PATCH-DOC", {"events": [
            {"kind": "ModelChanged", "model": {"id": self.slider}, "attr": "value", "new": phi}]})
        deadline = t0 + self.timeout
        needle = f'"model":{{"id":"{self.source}"}}'
        while time.perf_counter() < deadline:
            try:
                header, content = await self._read()
            except asyncio.TimeoutError:
                break
            if header["msgtype"] == "PATCH-DOC" and "ColumnDataChanged" in content and needle in content:
                return (time.perf_counter() - t0) * 1e3
        return float("nan")

    async def close(self):
        if self.ws is not None:
            self.ws.close()
            self.ws = None
