"""The explorer: one :class:`Explorer` per browser session.

Its ``param`` parameters are the whole state; widgets are made from them; one method,
:meth:`Explorer._solve`, calls :func:`rpam.explore` once per change and hands the result to
the three figures (updated in place), the readouts, the CSV download and the URL.
No formula of the paper is here: every number shown comes from rpam.
"""

from __future__ import annotations

import html
import io
import logging
import os
import weakref

import panel as pn
import param
from panel.io import hold
from panel.io.state import set_curdoc

import rpam

from . import browser
from . import gcpolicy
from . import query
from . import views
from .plots import MODEL_ORDER, Figures, family_text

log = logging.getLogger(__name__)

#: Models shown when a session opens.
DEFAULT_MODELS = ["double-shearing", "revised-double-shearing", "cosserat", "coaxial", "free-rotating"]
#: Presets offered (the paper's figure set-ups of rpam.PRESETS), in the paper's order.
PRESET_NAMES = ("fig1", "fig2a", "fig2b", "fig3", "fig4a", "fig4b", "fig5")
#: Delay of the text outputs after the last change [ms] (the plots are not delayed).
TEXT_DELAY_MS = 120
#: Positions of the time cursor over [0, t_end].
CURSOR_STEPS = 200
DEFAULT_VALUES = {
    "theta0": "0, 22.5, 45, 67.5, 90",
    "phi": "10, 20, 30, 40",
    "h": "0.5, 1, 1.5, 2, 3, 5",
}
FAMILY_LABELS = {"none": "none", "theta0": "θ_T⁰ [°]", "phi": "φ [°]", "h": "h [-]"}
# Controls whose messages are shown next to them.
CONTROLS = ("models", "phi", "h", "theta0", "A", "omega", "t_end", "rotation", "method", "dt",
            "family", "values", "window", "url", "other")
#: Test hook (issue 6, faults): ``RPAM_FAULT_INJECT=<stage>:<phi>[,<stage>:<phi>...]`` makes a
#: session whose φ equals <phi> raise inside the solve (stage ``explore``) or after it, where
#: Panel's own callback machinery gets the exception (stage ``publish``). Unset in every real
#: deployment; a malformed value is ignored.
FAULT_ENV = "RPAM_FAULT_INJECT"


def _read_fault(text):
    """{phi: stage} from the RPAM_FAULT_INJECT value."""
    out = {}
    for item in (text or "").split(","):
        try:
            stage, phi = item.split(":")
            if stage.strip() in ("explore", "publish"):
                out[float(phi)] = stage.strip()
        except ValueError:
            continue
    return out


_FAULT = _read_fault(os.environ.get(FAULT_ENV))


class InjectedFault(RuntimeError):
    """Raised by the RPAM_FAULT_INJECT test hook."""


def _maybe_fault(stage, phi):
    if _FAULT and _FAULT.get(phi) == stage:
        raise InjectedFault(f"{FAULT_ENV}: fault injected at the {stage} stage for phi = {phi:g}")


def _fmt(v):
    return f"{v:.6g}"


def _paragraph(text):
    """Plain text as one HTML paragraph (escaped)."""
    return f"<p>{html.escape(text)}</p>"


class Explorer(pn.viewable.Viewer):
    """RPAM explorer for one session: settings in, three live plots out."""

    models = param.ListSelector(default=list(DEFAULT_MODELS),
                                objects={rpam.MODELS[m].title: m for m in MODEL_ORDER},
                                label="Models shown (each in its own colour)")
    phi = param.Number(rpam.DEFAULTS["phi"], softbounds=(0.5, 90.0), step=0.5,
                       label="φ, angle of internal friction [°]")
    h = param.Number(rpam.DEFAULTS["h"], softbounds=(0.0, 10.0), step=0.05,
                     label="h, revised double-shearing parameter [-]")
    theta0 = param.Number(rpam.DEFAULTS["theta0"], softbounds=(-90.0, 180.0), step=0.5,
                          label="θ_T⁰, initial stress axis [°]")
    A = param.Number(rpam.DEFAULTS["A"], step=0.001, label="A, rate amplitude [1/s]")
    omega = param.Number(rpam.DEFAULTS["omega"], step=0.001, label="ω, rotation rate of the field [rad/s]")
    duration = param.Selector(default="t_end",
                              objects={"t_end [s]": "t_end", "rotation of θ_D [°]": "rotation"},
                              label="Duration given as")
    t_end = param.Number(rpam.DEFAULTS["t_end"], step=1.0, label="t_end, duration [s]")
    rotation = param.Number(360.0, step=10.0, label="Total rotation of θ_D [°]")
    method = param.Selector(default="adaptive", objects=["adaptive", "euler"],
                            label="Integration method (rate models)")
    dt = param.Number(rpam.DEFAULTS["dt"], step=1e-5, label="Δt, Euler step [s]")
    family = param.Selector(default="none",
                            objects={"none": "none", "θ_T⁰ [°]": "theta0", "φ [°]": "phi", "h [-]": "h"},
                            label="Curve family: vary")
    family_values = param.String(DEFAULT_VALUES["theta0"], label="Family values (comma-separated, unit of the varied parameter)")
    window_lo = param.Number(120.0, step=10.0, label="Average i from rotation [°]")
    window_hi = param.Number(360.0, step=10.0, label="to rotation [°]")
    x_axis = param.Selector(default="t", objects={"i against t [s]": "t", "i against θ_D [°]": "theta_D"},
                            label="Plot i against")
    cursor = param.Integer(0, bounds=(0, CURSOR_STEPS), label="Time cursor")
    csv_model = param.Selector(default="double-shearing",
                               objects={rpam.MODELS[m].title: m for m in MODEL_ORDER},
                               label="CSV of model")
    i_target = param.Number(-25.0, step=1.0, label="Target averaged i [°] (measured)")
    cal_tol = param.Number(1.0, step=0.1, label="Tolerance on the averaged i [°]")

    def __init__(self, session_args=None, **params):
        super().__init__(**params)
        self._view = None  # the last good rpam.Exploration
        self._tabs = None  # the layout, once built
        self._pending = None  # the scheduled text update, if any
        self._busy = False
        self.figures = Figures()
        self._messages = {c: pn.pane.Alert("", alert_type="danger", visible=False, margin=(0, 10),
                                           css_classes=["rpam-message", f"rpam-msg-{c}"])
                          for c in CONTROLS}
        self._notes = pn.pane.Alert("", alert_type="warning", visible=False, margin=(0, 10),
                                    css_classes=["rpam-notes"])
        self._caption = pn.pane.Markdown("", css_classes=["rpam-caption"], margin=(0, 10))
        # the text that changes with every solve is HTML we write (escaped), not Markdown:
        # rendering Markdown is ~1 ms of each change on the server
        self._readout = pn.pane.HTML("", css_classes=["rpam-readout"], margin=(0, 10))
        self._cursor_readout = pn.pane.HTML("", css_classes=["rpam-cursor"], margin=(0, 10))
        self._status = pn.pane.HTML("", css_classes=["rpam-status"], margin=(0, 10))
        self._build_widgets()
        if session_args is None and _served():
            session_args = pn.state.session_args
        if session_args:
            self._load_query(session_args)
        else:
            self._solve()
        self.param.watch(self._on_input, list(self._inputs()))
        self.param.watch(self._on_display, ["x_axis"])
        self.param.watch(self._on_cursor, ["cursor"])
        if _served():
            pn.state.on_session_destroyed(self._on_session_destroyed)
            # an exception in any callback of this session: a message here, not a broken page
            # (a per-session setting; a weak reference, so the session can still be freed)
            ref = weakref.WeakMethod(self._on_callback_error)
            pn.config.exception_handler = lambda exc: _call_or_log(ref, exc)
            pn.state.onload(self._update_url)  # the link in the address bar, once the page is up
            pn.state.onload(gcpolicy.session_started)
            browser.install(pn.state.curdoc)

    # --- state ------------------------------------------------------------------------------
    @staticmethod
    def _inputs():
        return ("models", "phi", "h", "theta0", "A", "omega", "duration", "t_end", "rotation",
                "method", "dt", "family", "family_values", "window_lo", "window_hi")

    def settings(self):
        """Every setting of the view (what the URL holds)."""
        out = {k: getattr(self, k) for k in self._inputs()}
        out["values"] = out.pop("family_values")
        out["x_axis"] = self.x_axis
        out["cursor"] = self.cursor
        return out

    def _current(self):
        return {k: getattr(self, k) for k in self._inputs()}

    def explore_kwargs(self, s=None):
        """The arguments of rpam.explore for settings ``s`` (default: the current ones)."""
        s = s or self._current()
        fam = None if s["family"] == "none" else s["family"]
        vals = ()
        if fam:
            vals, err = query.parse_values(s["family_values"])
            if err:
                raise rpam.ParameterError("values", s["family_values"], err)
        return dict(
            phi=s["phi"], h=s["h"], theta0=s["theta0"], A=s["A"], omega=s["omega"],
            t_end=s["t_end"], rotation=s["rotation"] if s["duration"] == "rotation" else None,
            method=s["method"], dt=s["dt"] if s["method"] == "euler" else None,
            family=fam, values=vals, window=(s["window_lo"], s["window_hi"]),
        )

    @staticmethod
    def _explore(s, kwargs):
        _maybe_fault("explore", s["phi"])
        return rpam.explore([m for m in MODEL_ORDER if m in s["models"]], **kwargs)

    @property
    def view(self):
        """The last good rpam.Exploration (what the plots show)."""
        return self._view

    # --- one solve per change -----------------------------------------------------------
    @staticmethod
    def _control_of(err, kwargs, duration):
        name = err.name
        if kwargs.get("family") and name == kwargs["family"]:
            return "values"
        if name == "t_end" and duration == "rotation":
            return "rotation"
        if name == "phi, h, theta0":
            return "values"
        return name if name in CONTROLS else "other"

    def _solve(self):
        """rpam.explore once for the current settings. On success every output is updated;
        on error the solver's message is shown next to its control and the last good plots
        are kept."""
        kwargs = {}
        try:
            kwargs = self.explore_kwargs()
            view = self._explore(self._current(), kwargs)
        except rpam.ParameterError as err:
            self._show_messages({self._control_of(err, kwargs, self.duration): str(err)})
            return False
        except Exception as err:  # never a traceback in the page; the log keeps it
            log.exception("explore failed")
            self._show_messages({"other": f"Could not compute this view ({type(err).__name__}: "
                                          f"{err}); the last good plots are kept."})
            return False
        self._show_messages({})
        self._publish(view)
        return True

    def _publish(self, view):
        """Every change of this solve goes to the browser as one message (with whatever
        else the browser change that caused it changed: see _one_message)."""
        with hold():
            self._publish_held(view)

    def _publish_held(self, view):
        _maybe_fault("publish", view.params["phi"])
        self._view = view
        self.figures.update(view, self.x_axis)
        self.figures.update_cursor(view, self._cursor_time(), self.x_axis)
        self._later(self._publish_text)

    def _publish_text(self):
        """The text outputs of the last solve: readouts, notes, CSV name, link, lock map."""
        if self._view is None:
            return
        self._update_readouts()
        self._update_csv_choices()
        self._update_url()
        self._update_lock()

    def _later(self, fn):
        """Run ``fn`` once the settings have been still for TEXT_DELAY_MS (at once when not
        served). Re-laying out the page's text costs the browser tens of ms per change, so
        while a slider moves only the plots follow it; the text catches up when it stops."""
        doc = pn.state.curdoc if _served() else None
        if doc is None:
            fn()
            return
        if self._pending is not None:
            try:
                doc.remove_timeout_callback(self._pending)
            except ValueError:
                pass

        def run():
            self._pending = None
            with set_curdoc(doc), hold(doc):
                fn()

        self._pending = doc.add_timeout_callback(run, TEXT_DELAY_MS)

    def _load_query(self, args):
        """Settings from a link. Text that is no number is reported by query.read, values out
        of range by the solver; each bad setting falls back to its default (the widgets
        never see it), then the view is solved."""
        objects = {"models": list(MODEL_ORDER), "duration": list(self.param.duration.objects),
                   "method": list(self.param.method.objects),
                   "family": list(self.param.family.objects),
                   "x_axis": list(self.param.x_axis.objects)}
        got, text_messages = query.read(args, objects)
        if "values" in got:
            got["family_values"] = got.pop("values")
        messages = {}

        def add(control, msg):
            messages[control] = (messages[control] + " " if control in messages else "") + msg

        for key, msg in text_messages.items():
            add({"window_lo": "window", "window_hi": "window", "duration": "t_end",
                 "x_axis": "url", "cursor": "url"}.get(key, key), msg)
        s = self._current()
        s.update({k: v for k, v in got.items() if k in s})
        if s["family"] != "none" and "family_values" not in got:
            s["family_values"] = DEFAULT_VALUES[s["family"]]
        defaults = {k: self.param[k].default for k in s}
        view = None
        for _ in range(2 * len(s)):
            kwargs = {}
            try:
                kwargs = self.explore_kwargs(s)
                view = self._explore(s, kwargs)
                break
            except rpam.ParameterError as err:
                control = self._control_of(err, kwargs, s["duration"])
                names = [n for n in _RESET.get(control, (control,)) if n in s and s[n] != defaults[n]]
                if not names:  # nothing left to blame: every setting back to its default
                    names = list(s)
                s.update({n: defaults[n] for n in names})
                add(control, f"From the link: {err}. Using the default instead.")
        if view is None:  # pragma: no cover - the defaults always solve
            s = dict(defaults)
            view = self._explore(s, self.explore_kwargs(s))
        for key in ("x_axis", "cursor"):  # view settings, not solver inputs
            if key in got:
                s[key] = got[key]
        self.param.update(**s)
        self._show_messages(messages)
        self._publish(view)

    def _on_input(self, *events):
        if self._busy:
            return
        self._busy = True
        try:
            for e in events:
                if e.name == "family" and e.new != "none" and e.new != e.old:
                    # a sensible default list for the newly varied parameter
                    self.family_values = DEFAULT_VALUES[e.new]
            self._solve()
        finally:
            self._busy = False

    def _on_display(self, *events):
        if self._view is not None:
            self.figures.update(self._view, self.x_axis)
            self.figures.update_cursor(self._view, self._cursor_time(), self.x_axis)
            self._update_url()

    def _cursor_time(self):
        if self._view is None:
            return 0.0
        return self._view.params["t_end"] * self.cursor / CURSOR_STEPS

    def _on_cursor(self, *events):
        if self._view is not None:
            t = self._cursor_time()
            with hold():
                self.figures.update_cursor(self._view, t, self.x_axis)
                self._update_cursor_readout(t)
                if self._w["cursor"].direction == 0:  # not while playing: one link per stop
                    self._update_url()

    # --- outputs ------------------------------------------------------------------------------
    def _show_messages(self, messages):
        for c, pane in self._messages.items():
            text = messages.get(c, "")
            if pane.object != text:  # most changes change no message: nothing to set
                pane.param.update(object=text, visible=bool(text))

    def _update_readouts(self):
        v = self._view
        lo, hi = v.params["window"]
        items = []
        for m, rows in v.mean_i.items():
            title = rpam.MODELS[m].title
            for value, mean, msg in rows:
                who = title if value is None else f"{title}, {family_text(v.family, value)}"
                if mean is not None:
                    items.append(f"{who}: ⟨i⟩ = {mean:.4f}°")
                elif m != "free-rotating":
                    items.append(f"{who}: no average — {msg}")
        if not v.mean_i:
            items.append("no model shown")
        self._readout.object = (
            f"<p><strong>Averaged i over {lo:g}°–{hi:g}° of rotation</strong> (rpam.window_mean_i)</p>"
            "<ul>" + "".join(f"<li>{html.escape(x)}</li>" for x in items) + "</ul>")
        notes = "\n\n".join(v.notes)
        self._notes.object = notes
        self._notes.visible = bool(notes)
        self._status.object = _paragraph(
            f"Solved: t_end = {_fmt(v.params['t_end'])} s, "
            f"{sum(len(b) for b in v.curves.values())} curve(s), "
            f"total rotation of θ_D {float(rpam.rotation_of(v.flow)[-1]):.6g}°."
        )
        self._update_cursor_readout(self._cursor_time())

    def _update_cursor_readout(self, t):
        s = rpam.state_at(self._view.flow, t)
        self._cursor_readout.object = _paragraph(
            f"t = {s['t']:.4g} s, θ_D = {s['theta_D']:.4g}°, θ_E = {s['theta_E']:.4g}°, "
            f"E = ({s['E_alpha']:.4g}, {s['E_beta']:.4g}), D = ({s['D_alpha']:.4g}, {s['D_beta']:.4g}) 1/s"
        )

    def _update_csv_choices(self):
        shown = [m for m in MODEL_ORDER if m in self._view.curves]
        objs = shown or list(MODEL_ORDER)
        if list(self.param.csv_model.objects) != objs:
            self.param.csv_model.objects = {rpam.MODELS[m].title: m for m in objs}
        if self.csv_model not in objs:
            self.csv_model = objs[0]
        name = self._csv_filename()
        if self._download.filename != name:
            self._download.filename = name

    def _csv_filename(self):
        v = self._view
        name = f"rpam-{self.csv_model}"
        if v is not None and self.csv_model in v.curves and len(v.curves[self.csv_model]) > 1:
            name += f"-{v.family}-family"
        return name + ".csv"

    def csv_text(self, model=None):
        """The solver's CSV of what is plotted for ``model`` (the family in one file)."""
        model = model or self.csv_model
        if self._view is None or model not in self._view.curves:
            return ""
        return self._view.to_csv(model)

    def _csv_download(self):
        self._download.filename = self._csv_filename()
        return io.StringIO(self.csv_text())

    def _update_url(self):
        loc = pn.state.location if _served() else None
        if loc is None:
            return
        search = query.write(self.settings())
        if loc.search != search:
            loc.search = search

    def apply_preset(self, name):
        """Set every parameter a preset of rpam.PRESETS names (one solve follows)."""
        p = rpam.get_preset(name)
        update = {"models": [m for m in MODEL_ORDER if m in p["models"]], "duration": "t_end",
                  "method": p.get("method", "adaptive")}
        for key in ("phi", "h", "theta0", "A", "omega", "t_end"):
            if key in p:
                update[key] = float(p[key])
        if "family" in p:
            update["family"] = p["family"]
            update["family_values"] = ", ".join(f"{v:g}" for v in p["values"])
        else:
            update["family"] = "none"
        self._busy = True
        try:
            self.param.update(**update)
        finally:
            self._busy = False
        ok = self._solve()
        self._caption.object = preset_caption(p)
        return ok

    # --- extra views -----------------------------------------------------------------------
    def calibrate(self):
        """rpam.calibrate_h for the current phi, theta0, A, omega and the target i."""
        try:
            c = rpam.calibrate_h(self.phi, self.i_target, self.cal_tol, theta0=self.theta0,
                                 A=self.A, omega=self.omega)
        except rpam.ParameterError as err:
            self._calibration = None
            self._cal_message.param.update(object=str(err), visible=True)
            self._cal_result.object = ""
            self._use_h.disabled = True
            return None
        self._calibration = c
        self._cal_message.param.update(object="", visible=False)
        self._cal_result.object = views.calibration_text(c)
        self._use_h.disabled = False
        return c

    def _apply_calibrated_h(self):
        c = self._calibration
        if c is None:
            return
        models = list(self.models)
        if "revised-double-shearing" not in models:
            models.append("revised-double-shearing")
        self.param.update(h=c.h, models=[m for m in MODEL_ORDER if m in models],
                          window_lo=c.window[0], window_hi=c.window[1], duration="rotation",
                          rotation=max(self.rotation, c.window[1]))

    def _on_tab(self, event):
        if event.new == 1 and self._lock is None:
            self._build_lock()

    def _build_lock(self):
        self._lock = views.LockFigure()
        self._lock_col.objects = [pn.pane.Bokeh(self._lock.fig, sizing_mode="stretch_width"),
                                  self._lock_text]
        self._update_lock()

    def _update_lock(self):
        if self._lock is None:
            return
        pts = views.lock_points(self._current(), self.models)
        self._lock.update(pts)
        self._lock_text.object = views.lock_text(pts)

    def _on_callback_error(self, exc):
        """Panel's exception handler for this session: a log line, a message to this user,
        the last good plots kept (other sessions never see it)."""
        # Panel has logged the traceback of a failed widget callback (panel.reactive); other
        # callbacks (timeouts, onload) reach here unlogged, so their traceback goes at debug
        log.error("callback failed in a session, shown to its user: %s: %s", type(exc).__name__, exc)
        log.debug("the failed callback", exc_info=(type(exc), exc, exc.__traceback__))
        self._busy = False
        self._show_messages({"other": f"Something went wrong with this change ({type(exc).__name__}: "
                                      f"{exc}); the last good plots are kept. Change a setting to go on."})

    def _on_session_destroyed(self, session_context):
        self._release()

    def _release(self):
        """Session closed: drop the results and the plotted data held for it, and the
        entries Panel's link registry keeps for this session's widgets (see _drop_links)."""
        self._view = None
        gcpolicy.session_closed()
        self._calibration = None
        self._lock = None
        self.figures.release()
        if self._tabs is not None:
            _drop_links(self._tabs)

    # --- layout ---------------------------------------------------------------------------
    def _build_widgets(self):
        W = pn.widgets
        self._w = {}
        sl = dict(width=300)
        self._w["models"] = W.CheckBoxGroup.from_param(self.param.models, inline=False, css_classes=["rpam-models"])
        for name in ("phi", "h", "theta0"):
            w = W.EditableFloatSlider.from_param(self.param[name], css_classes=[f"rpam-{name}"], **sl)
            _no_debounce(w)
            self._w[name] = w
        for name in ("A", "omega", "t_end", "rotation", "dt", "window_lo", "window_hi"):
            w = W.FloatInput.from_param(self.param[name], css_classes=[f"rpam-{name}"], **sl)
            _no_debounce(w)
            self._w[name] = w
        self._w["duration"] = W.RadioButtonGroup.from_param(self.param.duration, **sl)
        self._w["method"] = W.RadioButtonGroup.from_param(self.param.method, **sl)
        self._w["family"] = W.Select.from_param(self.param.family, css_classes=["rpam-family"], **sl)
        self._w["values"] = W.TextInput.from_param(self.param.family_values, css_classes=["rpam-values"], **sl)
        self._w["x_axis"] = W.RadioButtonGroup.from_param(self.param.x_axis, **sl)
        self._w["cursor"] = W.Player.from_param(self.param.cursor, start=0, end=CURSOR_STEPS,
                                                interval=80, loop_policy="loop", width=320,
                                                show_value=False, show_loop_controls=False,
                                                scale_buttons=0.7, name="Time cursor (play)",
                                                css_classes=["rpam-player"])
        self._w["csv_model"] = W.Select.from_param(self.param.csv_model, css_classes=["rpam-csv-model"], **sl)
        self._download = W.FileDownload(callback=self._csv_download, filename="rpam.csv",
                                        label="Download CSV of what is plotted", color="primary",
                                        width=300, css_classes=["rpam-download"])
        self._w["csv_model"].param.watch(lambda e: setattr(self._download, "filename",
                                                           self._csv_filename()), "value")
        # --- the "Calibrate h" view (rpam.calibrate_h) ---
        self._w["i_target"] = W.FloatInput.from_param(self.param.i_target, css_classes=["rpam-i_target"], **sl)
        self._w["cal_tol"] = W.FloatInput.from_param(self.param.cal_tol, css_classes=["rpam-cal_tol"], **sl)
        self._cal_button = W.Button(label="Calibrate h (rpam.calibrate_h)", color="primary", width=300,
                                    css_classes=["rpam-calibrate"])
        self._cal_button.on_click(lambda e: self.calibrate())
        self._use_h = W.Button(label="Use this h in the explorer", width=300, disabled=True,
                               css_classes=["rpam-use-h"])
        self._use_h.on_click(lambda e: self._apply_calibrated_h())
        self._cal_result = pn.pane.Markdown("", css_classes=["rpam-calibration"], margin=(0, 10))
        self._cal_message = pn.pane.Alert("", alert_type="danger", visible=False,
                                          css_classes=["rpam-message", "rpam-msg-calibrate"])
        self._calibration = None
        # --- the "Lock map" view, built when first shown (rpam computes the map once per process)
        self._lock = None
        self._lock_text = pn.pane.Markdown("", css_classes=["rpam-lock-text"], margin=(0, 10))
        self._lock_col = pn.Column(pn.pane.Markdown("Computing the lock map …"), sizing_mode="stretch_width")
        self._preset_buttons = []
        for name in PRESET_NAMES:
            p = rpam.PRESETS[name]
            b = W.Button(label=p["title"], width=62, margin=(2, 2), css_classes=[f"preset-{name}"])
            b.on_click(lambda e, n=name: self.apply_preset(n))
            self._preset_buttons.append(b)
        for w in [*self._w.values(), *self._preset_buttons, self._cal_button, self._use_h]:
            _one_message(w)

    def _with_message(self, *controls, widgets=()):
        items = [self._w[w] for w in widgets]
        items += [self._messages[c] for c in controls]
        return items

    def __panel__(self):
        m = self._messages
        sidebar = pn.Column(
            pn.pane.Markdown("### Models"), self._w["models"], m["models"],
            pn.pane.Markdown("### Material"),
            self._w["phi"], m["phi"], self._w["h"], m["h"], self._w["theta0"], m["theta0"],
            pn.pane.Markdown("### Designed field (eq 8)"),
            self._w["A"], m["A"], self._w["omega"], m["omega"],
            pn.pane.Markdown("### Duration and integration"),
            self._w["duration"], self._w["t_end"], m["t_end"], self._w["rotation"], m["rotation"],
            self._w["method"], m["method"], self._w["dt"], m["dt"],
            pn.pane.Markdown("### Curve family"),
            self._w["family"], m["family"], self._w["values"], m["values"],
            pn.pane.Markdown("### Readout window"),
            self._w["window_lo"], self._w["window_hi"], m["window"],
            pn.pane.Markdown("### Download"),
            self._w["csv_model"], self._download,
            width=340, scroll=False,
        )
        presets = pn.Column(
            pn.pane.Markdown("**Presets — the paper's figures:**", margin=(0, 10)),
            pn.Row(*self._preset_buttons),
            self._caption,
        )
        main = pn.Column(
            pn.pane.Markdown("## RPAM explorer — Jiang & Harris, double-shearing type models", margin=(0, 10)),
            presets, m["url"], m["other"], self._notes,
            pn.Row(pn.Column(pn.pane.Markdown("**Time cursor**", margin=(0, 10)), self._w["cursor"]),
                   pn.Column(self._w["x_axis"], self._cursor_readout)),
            pn.Row(pn.pane.Bokeh(self.figures.strain, sizing_mode="stretch_width"),
                   pn.pane.Bokeh(self.figures.theta, sizing_mode="stretch_width"),
                   sizing_mode="stretch_width"),
            pn.Row(pn.pane.Bokeh(self.figures.dev, sizing_mode="stretch_width"),
                   pn.Column(self._readout, self._status, width=420),
                   sizing_mode="stretch_width"),
            sizing_mode="stretch_width",
        )
        explorer = pn.Row(sidebar, main, sizing_mode="stretch_width")
        lock = pn.Column(
            pn.pane.Markdown(
                "## Lock map\nUnder the designed field both rate models reduce to one forced phase "
                "equation, du/dτ = 1 + a cos u − b cos τ (see `docs/theory.md`). Where ρ = 0 the "
                "stress axes lock to the strain-rate axes (the paper's *stable delayed*); elsewhere "
                "θ_T slips by whole turns. The markers move with the explorer's φ, h, A and ω.",
                margin=(0, 10)),
            self._lock_col, sizing_mode="stretch_width")
        calib = pn.Column(
            pn.pane.Markdown(
                "## Calibrate h\nThe h of the revised double-shearing model that gives a measured "
                "averaged deviation i over 120°–720° of rotation (paper §4.6, Fig 6), for the "
                "explorer's φ, θ_T⁰, A and ω.", margin=(0, 10)),
            self._w["i_target"], self._w["cal_tol"], self._cal_button, self._cal_message,
            self._cal_result, self._use_h)
        self._tabs = pn.Tabs(("Explorer", explorer), ("Lock map", lock), ("Calibrate h", calib),
                             dynamic=False, sizing_mode="stretch_width", css_classes=["rpam-tabs"])
        self._tabs.param.watch(self._on_tab, "active")
        return self._tabs


#: Settings reset together when the solver blames a control (a link's values).
_RESET = {"window": ("window_lo", "window_hi"), "rotation": ("rotation", "duration"),
          "dt": ("dt", "method"), "values": ("family_values", "family"), "other": ()}


def _busy_write_lock():
    """The write lock of this session's websocket when a message is being written on it
    (the same private check Panel makes in ``panel.io.document.unlocked``)."""
    doc = pn.state.curdoc
    ctx = getattr(doc, "session_context", None)
    session = getattr(ctx, "session", None)
    for conn in getattr(session, "_subscribed_connections", ()):
        lock = getattr(conn._socket, "write_lock", None)
        if lock is not None and lock._block._value == 0:
            return lock
    return None


def _served():
    """True inside a served session (not in tests that build an Explorer directly)."""
    return pn.state.curdoc is not None and pn.state.curdoc.session_context is not None


def preset_caption(p):
    """One line under the preset buttons: the figure, what it shows, and where it is checked."""
    sec = p.get("section", "")
    return (f"**{p['title']}** — {p['caption']}. (Paper §{sec}; see `REPRODUCTION.md` §{sec}.)")


def _call_or_log(ref, exc):
    handler = ref()
    if handler is None:  # the session is gone: only the log can hear it
        log.error("callback failed after its session closed", exc_info=(type(exc), exc, exc.__traceback__))
    else:
        handler(exc)


def _drop_links(root):
    """Forget the JS links Panel registered for the widgets under ``root``.

    ``panel.links.Callback.registry`` is a class-level WeakKeyDictionary keyed by widget;
    EditableFloatSlider registers a jscallback on its own text box whose ``args`` hold the
    slider, which (through its watchers) holds the box and this Explorer again: the value
    keeps its weak key alive, so without this every closed session stayed in memory for
    the life of the process (found by benchmarks/soak.py; tests/test_app_memory.py).
    """
    from panel.links import Callback

    for obj in root.select():
        Callback.registry.pop(obj, None)


def _no_debounce(widget):
    """Handle this widget's browser changes at once instead of after Panel's 50 ms debounce,
    and without Panel's busy bookkeeping.

    Panel delays each browser-side change by ``Syncable._debounce`` (50 ms) to coalesce
    bursts; changes arriving while one is handled are merged anyway, and a solve here takes
    ~10-30 ms, so the delay only adds latency (../shared/PERFORMANCE-NOTES.md). Panel also
    records every change in the process-wide ``pn.state.busy`` counter (for busy indicators,
    which this app has none of; with 50 sessions it is ~1 ms of each change, measured under
    benchmarks/load.py): ``_busy__ignore`` names the properties it skips. Private attributes
    of Panel 1.x, set per instance; harmless if a later Panel drops them.
    """
    for w in _parts(widget):
        w._debounce = 0
        w._busy__ignore = [*type(w)._busy__ignore, "value", "value_throttled"]


def _parts(widget):
    """A widget and the widgets it is made of (an EditableFloatSlider's slider and box)."""
    return [widget] + [getattr(widget, a) for a in ("_slider", "_value_edit") if hasattr(widget, a)]


def _one_message(widget):
    """Everything one browser change or click of ``widget`` changes leaves in one message,
    sent the moment the websocket is free.

    Panel handles a browser change in ``_change_event`` (a click in ``_process_bokeh_event``)
    while Bokeh is still writing its "OK" reply to the browser's message: the websocket's
    write lock is held, so each message made then is queued and retried after a 10 ms sleep
    (``panel.io.document._dispatch_msgs``). An EditableFloatSlider's slider change also
    sets its text box (one such message) before the solve publishes the plots (another).
    Here the handling waits for the lock (the reply is written within a few milliseconds of
    the patch arriving) and runs under one ``hold`` of the document: the text box and the
    plots go out together, at once. Each message costs the server its serialisation over
    all of the session's models (~2 ms with 50 sessions open, measured with
    benchmarks/load.py). Private methods of Panel 1.x, wrapped per instance; if a later
    Panel drops them, changes are handled as before. Applied to the widget and its parts
    (:func:`_parts`), as :func:`_no_debounce` is."""
    for w in _parts(widget):
        for name in ("_change_event", "_process_bokeh_event"):
            handle = getattr(w, name, None)
            if handle is not None:
                setattr(w, name, _held_when_free(handle))


def _held_when_free(handle):
    """``handle(doc, *args)`` under one hold of ``doc``, once its websocket is free."""

    def held(doc, *args):
        lock = _busy_write_lock()
        if lock is None:
            with hold(doc):
                handle(doc, *args)
            return

        async def when_free():
            async with lock:
                pass
            ctx = doc.session_context
            if ctx is not None and ctx.destroyed:  # the browser left meanwhile
                return
            with set_curdoc(doc):
                try:
                    with hold(doc):
                        handle(doc, *args)
                except Exception as exc:  # as Panel's own _change_coroutine does
                    pn.state._handle_exception(exc)

        doc.add_next_tick_callback(when_free)

    return held
