"""The controls of a session: widgets made from the :class:`~.state.SessionState`
parameters, a message pane next to each control, and the sidebar that holds them. Some are
made when first needed: the message panes, the boxes of the flows other than the RPAM field
(flow_controls.py), and those under the sidebar's "More" toggle (:data:`MORE_WIDGETS`).

Every widget writes the state; what follows a change (one solve, fanned out to the views)
is the Explorer's business. Browser changes of each control skip Panel's debounce and go
out as one message (workarounds.py).
"""

from __future__ import annotations

import math

import panel as pn

from ..compat_versions import button_color, label
from ..patches import panes
from ..patches.workarounds import no_debounce, one_message, slider_on_step
from ..state import CONTROLS, CURSOR_STEPS
from ..steps import Steps
from .flow_controls import FLOW_CONTROLS, FlowControls
from .messages import Messages, message_pane

#: The message panes above the plots: a link's settings ("url") and what belongs to no control.
TOP_MESSAGES = ("url", "other")

#: How the boxes of A and omega show their value (numbro format: 4 decimals).
SHOWN_FORMAT = "0.0000"
#: Sliders: the material parameters; number boxes: the rest.
SLIDERS = ("phi", "h", "theta0")
NUMBERS = ("chi", "A", "omega", "t_end", "rotation", "dt", "window_lo", "window_hi")
#: The widgets under the "more" toggle of the sidebar, built when it is first opened (or a
#: message is shown for one of their controls, :data:`MORE_CONTROLS`): most sessions of a
#: class never change them, and each widget made at opening is a part of every session's
#: opening (docs/deployment.md). Their settings are the state's all the same: a link, a
#: preset or a tour sets them whether or not they are built.
MORE_WIDGETS = ("duration", "t_end", "rotation", "method", "dt", "family", "values", "window_lo", "window_hi")
MORE_CONTROLS = ("t_end", "rotation", "method", "dt", "family", "values", "window")
MORE_LABEL = "More: duration, integration, curve family, readout window"


def heading(text):
    """A heading of the sidebar (static HTML: Panel's Markdown pane renders its text for
    each session, about half a millisecond each)."""
    return panes.HTML(f"<h3>{text}</h3>", margin=(5, 10, 0, 10))


def pi_multiple(value, places=4):
    """``value / pi`` as text ('0.04') when it has at most ``places`` decimals, else None."""
    k = value / math.pi
    r = round(k, places)
    if r == 0 or abs(k - r) > 1e-12 * max(1.0, abs(k)):
        return None
    return f"{r:g}"


class BoxSlider(pn.Column):
    """A number box over a slider, both made from one parameter of the session's state: a
    value typed in the box or set by the slider is the parameter's, and the parameter's
    value is shown by both (a value outside the slider's range puts its handle at an end).

    Panel's EditableFloatSlider looks the same but is six Panel objects (its widget, the
    slider, the box, a label, a row, a column) with a JS callback, and kept each session's
    opening ~10 ms longer per slider in-process; this is three. The box has no start or end
    (a value out of range is the solver's to refuse, beside the control)."""

    def __init__(self, parameter, width=300, css_classes=(), **params):
        self.box = pn.widgets.FloatInput.from_param(parameter, start=None, end=None,
                                                    width=width, margin=(5, 10, 0, 10))
        self.slider = pn.widgets.FloatSlider.from_param(parameter, name="", show_value=False,
                                                        width=width, margin=(2, 10, 5, 10))
        super().__init__(self.box, self.slider, css_classes=list(css_classes), **params)


class Controls(Steps):
    """The widgets of one session (``widgets[name]``) and their messages (``messages[c]``)."""

    def _made(self, state, csv_download):
        W = pn.widgets
        self._state = state
        p = state.param
        self.widgets = w = {}
        sl = dict(width=300)
        w["models"] = W.CheckBoxGroup.from_param(p.models, inline=False, css_classes=["rpam-models"])
        for name in SLIDERS:
            w[name] = BoxSlider(p[name], css_classes=[f"rpam-{name}"], **sl)
            no_debounce(w[name])
            slider_on_step(w[name])
            yield
        for name in NUMBERS:
            if name not in MORE_WIDGETS:
                self._number(name)
        yield
        w["x_axis"] = W.RadioButtonGroup.from_param(p.x_axis, css_classes=["rpam-x-axis"], **sl)
        w["layout"] = W.RadioButtonGroup.from_param(p.layout, width=300, css_classes=["rpam-layout"])
        w["cursor"] = W.Player.from_param(p.cursor, start=0, end=CURSOR_STEPS,
                                          interval=80, loop_policy="loop", width=320,
                                          show_value=False, show_loop_controls=False,
                                          scale_buttons=0.7, name="Time cursor (play)",
                                          css_classes=["rpam-player"])
        w["csv_model"] = W.Select.from_param(p.csv_model, css_classes=["rpam-csv-model"], **sl)
        self.download = W.FileDownload(callback=csv_download, filename="rpam.csv",
                                       label="Download CSV of what is plotted", **button_color("primary"),
                                       width=300, css_classes=["rpam-download"])
        yield
        # a control's message pane is made the first time it has a message (most sessions
        # never show most of them, and each is a Bokeh model of every session's opening);
        # so are the two above the plots ("url", "other"), placed by ``place_top``
        self._col = None  # the sidebar, once laid out
        self._after = {}  # control -> what its message follows in the sidebar
        self.place_top = None  # (control, pane) -> None: set by the main column, once laid out
        self.messages = Messages(self._make_message)
        # the flow selector; its parameter boxes are built when another flow is first chosen
        self.flow = FlowControls(state, w, self.messages, sl)
        # "= 0.04π" under A and omega where the value is such a multiple (pi_multiple)
        self.pi_text = {name: panes.HTML("", css_classes=[f"rpam-pi-{name}"], margin=(0, 10))
                        for name in ("A", "omega")}
        self.show_pi(state)
        state.param.watch(lambda e: self.show_pi(state), ["flow"])  # the π multiples are the field's
        # duration, integration, curve family and readout window: built when first opened
        self.more = pn.widgets.Toggle(**label(MORE_LABEL), value=False, width=300, margin=(10, 10, 5, 10),
                                      css_classes=["rpam-more"])
        self.more_area = None  # their Column, once built
        self.more.param.watch(self._on_more, "value")
        for widget in [*w.values(), self.more]:
            one_message(widget)

    def _number(self, name):
        # A and omega as a person writes them (the exact value stays in the link and CSV)
        fmt = dict(format=SHOWN_FORMAT) if name in ("A", "omega") else {}
        w = self.widgets[name] = pn.widgets.FloatInput.from_param(
            self._state.param[name], css_classes=[f"rpam-{name}"], **fmt, width=300)
        no_debounce(w)
        return w

    # --- the settings built when first opened ----------------------------------------------
    def _on_more(self, event):
        if event.new:
            self.build_more()
        if self.more_area is not None and self.more_area.visible != event.new:
            self.more_area.visible = event.new

    def open_more(self):
        """Build (once) and show the duration, integration, family and window settings."""
        self.build_more()
        self.more.value = True

    def build_more(self):
        """The widgets of :data:`MORE_WIDGETS` and their headings (once), placed after the
        toggle in the sidebar when it is laid out (else by :meth:`sidebar`)."""
        if self.more_area is not None:
            return self.more_area
        W, p, w, sl = pn.widgets, self._state.param, self.widgets, dict(width=300)
        w["duration"] = W.RadioButtonGroup.from_param(p.duration, css_classes=["rpam-duration"], **sl)
        self._number("t_end")
        self._number("rotation")
        w["method"] = W.RadioButtonGroup.from_param(p.method, css_classes=["rpam-method"], **sl)
        self._number("dt")
        w["family"] = W.Select.from_param(p.family, css_classes=["rpam-family"], **sl)
        w["values"] = W.TextInput.from_param(p.family_values, css_classes=["rpam-values"], **sl)
        self._number("window_lo")
        self._number("window_hi")
        for name in MORE_WIDGETS:
            one_message(w[name])
        items = [
            (heading("Duration and integration"), None),
            (w["duration"], None), (w["t_end"], "t_end"), (w["rotation"], "rotation"),
            (w["method"], "method"), (w["dt"], "dt"),
            (heading("Curve family"), None), (w["family"], "family"), (w["values"], "values"),
            (heading("Readout window"), None), (w["window_lo"], None), (w["window_hi"], "window"),
        ]
        self.more_area = area = pn.Column(*self._with_messages(items), margin=0,
                                          visible=bool(self.more.value))
        if self._col is not None:
            self._col.insert(self._col.objects.index(self.more) + 1, area)
        return area

    def _with_messages(self, items):
        """The objects of ``items`` ((object, control whose message follows it or None)),
        with each message already made after its control; the controls' anchors noted."""
        objects = []
        for obj, c in items:
            objects.append(obj)
            if c is not None:
                self._after[c] = obj
                if c in self.messages:  # a message made before the page was laid out
                    objects.append(self.messages[c])
        return objects

    def show(self, messages):
        """Show ``messages`` ({control: text}) and hide every other message pane; a pane
        whose text stays the same is not touched (each set is a websocket message). A
        message of a flow box not built (a link's table flow, refused) shows under the flow."""
        messages = dict(messages)
        for c in [c for c in messages if c not in self.messages and (c in FLOW_CONTROLS or c not in CONTROLS)]:
            text = messages.pop(c)
            to = "flow" if c in FLOW_CONTROLS else "other"
            messages[to] = (messages[to] + " " if to in messages else "") + text
        for c, text in messages.items():
            if text:
                if c in MORE_CONTROLS and not self.more.value:
                    self.open_more()  # built (once) and shown: the message beside its control
                self.messages[c]  # made (and placed) now if it was not yet
        for c, pane in list(self.messages.items()):
            text = self.flow.shown(messages.get(c, ""))
            if pane.object != text:
                pane.param.update(object=text, visible=bool(text))

    def _make_message(self, c):
        """The message pane of control ``c``, made now and placed after its control (above
        the plots for ``"url"`` and ``"other"``)."""
        if c in TOP_MESSAGES:
            pane = message_pane(c)
            if self.place_top is not None:
                self.place_top(c, pane)
            return pane
        if c not in CONTROLS or c in FLOW_CONTROLS:
            raise KeyError(c)
        if c in MORE_CONTROLS:
            self.build_more()
        pane = message_pane(c)
        col = self.more_area if c in MORE_CONTROLS else self._col  # the column that holds c
        if col is not None:
            anchor = self._after[c]
            col.insert(col.objects.index(anchor) + 1, pane)
        return pane

    def show_pi(self, state):
        """The π multiple of A and omega beside their boxes (or nothing)."""
        for name, unit in (("A", "1/s"), ("omega", "rad/s")):
            k = pi_multiple(getattr(state, name)) if state.flow == "rpam" else None
            text = "" if k is None else f"<p>= {k}π {unit}</p>"
            if self.pi_text[name].object != text:
                self.pi_text[name].object = text

    def sidebar(self):
        w, pi = self.widgets, self.pi_text
        # (object, control whose message follows it or None)
        items = [
            (heading("Models"), None), (w["models"], "models"),
            (heading("Material"), None),
            (w["phi"], "phi"), (w["h"], "h"), (w["theta0"], "theta0"), (w["chi"], "chi"),
            (heading("Flow: the loading path"), None), (w["flow"], "flow"),
            (w["A"], None), (pi["A"], "A"), (w["omega"], None), (pi["omega"], "omega"),
            # the areas built when first needed, if they were before the layout
            *([(self.flow.area, None)] if self.flow.area is not None else []),
            (self.more, None), *([(self.more_area, None)] if self.more_area is not None else []),
            (heading("Download"), None), (w["csv_model"], None), (self.download, None),
        ]
        col = pn.Column(*self._with_messages(items), width=340, scroll=False)
        self._col = col
        if self.flow.area is None:  # the flow's boxes go after omega's message when built
            def place(area):
                at = col.objects.index(pi["omega"]) + 1
                if "omega" in self.messages:
                    at = col.objects.index(self.messages["omega"]) + 1
                col.insert(at, area)
            self.flow.place = place
        return col
