"""The explorer: one :class:`Explorer` per browser session.

It composes one :class:`~.state.SessionState` (every setting, as ``param`` parameters) and
the views that read it: the controls (controls.py), the curves with the guided tours and the
eps_v plot (curves.py, tours_view.py, volume_plot.py), and the element, lock map and
calibration tabs (element_view.py, lockmap_view.py, calibration_view.py), each built when
its tab is first shown. One method, :meth:`Explorer._solve`, calls :func:`rpam.explore` once per change
and hands the result to every view that exists (updated in place), the CSV download and the
URL. No formula of the paper is here: every number shown comes from rpam.
"""

from __future__ import annotations

import io
import logging
import weakref

import panel as pn
from bokeh.models import CustomJS
from panel.io import hold
from panel.io.state import set_curdoc

import rpam

from . import compat, faults, query
from .patches import browser
from .patches.notebook import ExplorerTabs
from .patches.workarounds import drop_links, served
from .serving import gcpolicy
from .serving.turns import servable_in_parts
from .state import (CURSOR_STEPS, DEFAULT_VALUES, INPUTS, RESET, VIEW_SETTINGS, SessionState,
                    control_of, explore_kwargs, models_of)
from .steps import Steps
from .views import a11y
from .views.calibration import CalibrationView
from .views.controls import Controls
from .views.curves import STRAIN_LATER, CurvesView, preset_caption
from .views.data import DataView
from .views.element import ElementView
from .views.exercise import from_link as exercise_from_link
from .views.lockmap import LockMapView
from .views.plots import MODEL_ORDER

log = logging.getLogger(__name__)

#: The Exploration of the default settings, solved once per process and handed to every
#: session that opens with them (a class opening the link): rpam's results are immutable
#: (frozen, with read-only mappings and arrays; tests/app/test_explorer.py), so no session can change
#: what another is shown. Any other settings are solved per session, as always.
_SHARED = {}

#: Delay of the text outputs after the last change [ms] (the plots are not delayed).
TEXT_DELAY_MS = 120
#: The tabs after the first, built when first shown: (title, attribute, class).
LAZY_TABS = (("Element", "element", ElementView), ("Lock map", "lockmap", LockMapView),
             ("Calibrate h", "calibration", CalibrationView), ("Data", "data", DataView))


class Explorer(Steps, pn.viewable.Viewer):
    """RPAM explorer for one session: settings in, live plots out.

    ``Explorer(session_args)`` builds it at once; ``Explorer.in_steps(session_args)`` (a
    generator, steps.Steps) a part at a time, at most about 15 ms each in-process: a server
    builds a session so (turns.py), to let the changes of the sessions already open run in
    between."""

    def _made(self, session_args=None, **params):
        """The work of building the explorer, pausing (``yield``) between its parts."""
        compat.check()  # one line (compat.UnsupportedVersions) outside the supported versions
        pn.viewable.Viewer.__init__(self, **params)
        self.state = SessionState()
        self._view = None  # the last good rpam.Exploration
        self._tabs = None  # the layout, once built
        self._pending = None  # the scheduled text update, if any
        self._busy = False
        # the link is written once the page is up: a value written before would reach the
        # page with the document, the page would send back its own address as it starts,
        # and the two could cross (Location.from_request holds the address until then)
        self._page_up = False
        if session_args is None and served():
            session_args = pn.state.session_args
        # ?exercise=NAME&student=ID: the student's variant, its settings under the link's own
        self.exercise, session_args = exercise_from_link(session_args)
        # a link that names no layout, opened on a phone: built in the phone layout at once
        # (its page opens itself again in another where its viewport says so: views/a11y.py)
        if served() and "layout" not in (session_args or {}):
            guess = a11y.layout_of_agent(pn.state.headers.get("User-Agent"))
            if guess is not None:
                self.state.layout = guess
        # a session that opens with the default settings is shown the process's solve of
        # them (_explore): its figures are copied already showing it (plots.Figures.copied)
        shown = _SHARED.get("defaults") if not session_args else None
        if shown is not None:
            shown = (shown, self._cursor_time(shown), self.state.x_axis)
        self.curves = yield from CurvesView.in_steps(self.apply_preset, self.apply_settings, shown=shown)
        yield
        self.controls = yield from Controls.in_steps(self.state, self._csv_download)
        yield
        self.controls.widgets["csv_model"].param.watch(
            lambda e: setattr(self.controls.download, "filename", self._csv_filename()), "value")
        self.element = None  # built when its tab is first shown
        self.lockmap = None
        self.calibration = None
        self.data = None
        self._element_stale = False
        self._lazy_cols = {}
        if session_args:
            self._load_query(session_args)
        else:
            self._solve()
        self.curves.drawn()  # (if the first solve failed, its figures keep what they show)
        self.state.param.watch(self._on_input, list(INPUTS))
        self.state.param.watch(self._on_display, ["x_axis"])
        self.state.param.watch(self._on_cursor, ["cursor"])
        self.state.param.watch(self._on_layout, ["layout"])
        if served():
            pn.state.on_session_destroyed(self._on_session_destroyed)
            # an exception in any callback of this session: a message here, not a broken page
            # (a per-session setting; a weak reference, so the session can still be freed)
            ref = weakref.WeakMethod(self._on_callback_error)
            pn.config.exception_handler = lambda exc: _call_or_log(ref, exc)
            pn.state.onload(self._on_page_up)  # the link in the address bar, once the page is up
            pn.state.onload(gcpolicy.session_started)
            browser.install(pn.state.curdoc)
            a11y.install(pn.state.curdoc, self._accessible_names())
            pn.state.curdoc.js_on_event("document_ready", CustomJS(code=STRAIN_LATER))
            # and at once: when a class opens the page together, many sessions are built
            # before the first page is up, and each automatic collection of the oldest
            # generation would walk all of them (gcpolicy.py)
            gcpolicy.session_started()

    def _accessible_names(self):
        """{css class: accessible name} of the controls that have no name of their own in the
        page (views/a11y.py): the sliders' handles and the groups of buttons."""
        p = self.state.param
        names = {f"rpam-{n}": p[n].label for n in ("phi", "h", "theta0")}
        names.update({"rpam-presets": "Presets: the paper's figures", "rpam-layout": p.layout.label,
                      "rpam-x-axis": p.x_axis.label, "rpam-models": p.models.label,
                      "rpam-duration": p.duration.label, "rpam-method": p.method.label})
        return names

    @property
    def view(self):
        """The last good rpam.Exploration (what the plots show)."""
        return self._view

    @property
    def figures(self):
        return self.curves.figures

    def settings(self):
        """Every setting of the view (what the URL holds)."""
        return self.state.settings()

    # --- one solve per change -----------------------------------------------------------
    @staticmethod
    def _explore(s, kwargs):
        faults.maybe_fault("explore", s["phi"])
        if s != SessionState.defaults():
            return rpam.explore(models_of(s), **kwargs)
        view = _SHARED.get("defaults")
        if view is None:
            view = _SHARED["defaults"] = rpam.explore(models_of(s), **kwargs)
        return view

    def _solve(self):
        """rpam.explore once for the current settings. On success every output is updated;
        on error the solver's message is shown next to its control and the last good plots
        are kept."""
        kwargs = {}
        s = self.state.current()
        try:
            kwargs = explore_kwargs(s)
            view = self._explore(s, kwargs)
        except rpam.ParameterError as err:
            self.controls.show({control_of(err, kwargs, s["duration"]): str(err)})
            return False
        except Exception as err:  # never a traceback in the page; the log keeps it
            log.exception("explore failed")
            self.controls.show({"other": f"Could not compute this view ({type(err).__name__}: "
                                         f"{err}); the last good plots are kept."})
            return False
        self.controls.show({})
        self._publish(view)
        return True

    def _publish(self, view):
        """Every change of this solve goes to the browser as one message (with whatever
        else the browser change that caused it changed: see workarounds.one_message)."""
        with hold():
            faults.maybe_fault("publish", view.params["phi"])
            self._view = view
            self.curves.plots(view, self._cursor_time(), self.state.x_axis)
            self._update_element()
            self._later(self._publish_text)

    def _publish_text(self):
        """The text outputs of the last solve: readouts, CSV name, link, lock map."""
        if self._view is None:
            return
        self.curves.text(self._view, self._cursor_time())
        self.controls.show_pi(self.state)
        self._update_csv_choices()
        self._update_url()
        if self.lockmap is not None:
            self.lockmap.update()

    def _update_element(self):
        """New frames for the element view, if it exists: at once while its tab is shown,
        else when the tab is next shown (its frames are the largest message of a change)."""
        if self.element is None:
            return
        if self._tabs is not None and self._tab_attr(self._tabs.active) != "element":
            self._element_stale = True
            return
        self._element_stale = False
        self.element.update(self._view, self.state.cursor)

    def _later(self, fn):
        """Run ``fn`` once the settings have been still for TEXT_DELAY_MS (at once when not
        served, and while the session is being built: nothing is shown yet, and the text then
        goes out with the document instead of in a message of its own after it). Re-laying
        out the page's text costs the browser tens of ms per change, so while a slider moves
        only the plots follow it; the text catches up when it stops."""
        doc = pn.state.curdoc if served() and self._tabs is not None else None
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
        st = self.state
        got, text_messages = query.read(args, st.query_objects())
        if "values" in got:
            got["family_values"] = got.pop("values")
        messages = {}

        def add(control, msg):
            messages[control] = (messages[control] + " " if control in messages else "") + msg

        for key, msg in text_messages.items():
            add({"window_lo": "window", "window_hi": "window", "duration": "t_end",
                 "x_axis": "url", "cursor": "url", "layout": "url"}.get(key, key), msg)
        s = st.current()
        s.update({k: v for k, v in got.items() if k in s})
        if s["family"] != "none" and "family_values" not in got:
            s["family_values"] = DEFAULT_VALUES[s["family"]]
        defaults = st.defaults()
        view = None
        for _ in range(2 * len(s)):
            kwargs = {}
            try:
                kwargs = explore_kwargs(s)
                view = self._explore(s, kwargs)
                break
            except rpam.ParameterError as err:
                control = control_of(err, kwargs, s["duration"])
                names = [n for n in RESET.get(control, (control,)) if n in s and s[n] != defaults[n]]
                if not names:  # nothing left to blame: every setting back to its default
                    names = list(s)
                s.update({n: defaults[n] for n in names})
                add(control, f"From the link: {err}. Using the default instead.")
        if view is None:  # pragma: no cover - the defaults always solve
            s = dict(defaults)
            view = self._explore(s, explore_kwargs(s))
        for key in VIEW_SETTINGS:  # view settings, not solver inputs
            if key in got:
                s[key] = got[key]
        st.param.update(**s)
        self.controls.show(messages)
        self._publish(view)

    def _on_input(self, *events):
        if self._busy:
            return
        self._busy = True
        try:
            self.curves.show_preset(None)  # the settings are no longer the preset's
            for e in events:
                if e.name == "family" and e.new != "none" and e.new != e.old:
                    # a sensible default list for the newly varied parameter
                    self.state.family_values = DEFAULT_VALUES[e.new]
                if e.name == "flow" and e.new != "rpam" and self.state.duration == "rotation":
                    # a duration by rotation is the RPAM field's: keep the duration, in seconds
                    t_end = self._view.params["t_end"] if self._view is not None else self.state.t_end
                    self.state.param.update(duration="t_end", t_end=float(t_end))
            self._solve()
        finally:
            self._busy = False

    def _on_display(self, *events):
        if self._view is not None:
            self.curves.plots(self._view, self._cursor_time(), self.state.x_axis)
            self._update_url()

    def _on_layout(self, *events):
        with hold():
            self.curves.arrange(self.state.layout)
            self._update_url()

    def _cursor_time(self, view=None):
        """The time cursor's time [s] in ``view`` (default: the view shown)."""
        view = self._view if view is None else view
        if view is None:
            return 0.0
        return view.params["t_end"] * self.state.cursor / CURSOR_STEPS

    def _on_cursor(self, *events):
        if self._view is not None:
            with hold():
                self.curves.cursor(self._view, self._cursor_time(), self.state.x_axis)
                if self.controls.widgets["cursor"].direction == 0:  # not while playing: one link per stop
                    self._update_url()

    # --- outputs ------------------------------------------------------------------------------
    def _update_csv_choices(self):
        st = self.state
        shown = [m for m in MODEL_ORDER if m in self._view.curves]
        objs = shown or list(MODEL_ORDER)
        if list(st.param.csv_model.objects) != objs:
            st.param.csv_model.objects = {rpam.MODELS[m].title: m for m in objs}
        if st.csv_model not in objs:
            st.csv_model = objs[0]
        name = self._csv_filename()
        if self.controls.download.filename != name:
            self.controls.download.filename = name

    def _csv_filename(self):
        v, model = self._view, self.state.csv_model
        name = f"rpam-{model}"
        if v is not None and model in v.curves and len(v.curves[model]) > 1:
            name += f"-{v.family}-family"
        return name + ".csv"

    def csv_text(self, model=None):
        """The solver's CSV of what is plotted for ``model`` (the family in one file)."""
        model = model or self.state.csv_model
        if self._view is None or model not in self._view.curves:
            return ""
        return self._view.to_csv(model)

    def _csv_download(self):
        self.controls.download.filename = self._csv_filename()
        return io.StringIO(self.csv_text())

    def _on_page_up(self):
        self._page_up = True
        self._update_url()

    def _update_url(self):
        loc = pn.state.location if served() and self._page_up else None
        if loc is None:
            return
        search = query.write(self.settings()) + (self.exercise.link_suffix() if self.exercise else "")
        if loc.search != search:
            loc.search = search

    def apply_preset(self, name):
        """Set every parameter a preset of rpam.PRESETS names (one solve follows)."""
        p = rpam.get_preset(name)
        update = {"models": [m for m in MODEL_ORDER if m in p["models"]], "duration": "t_end",
                  "method": p.get("method", "adaptive"), "flow": "rpam"}  # the paper's field
        for key in ("phi", "h", "theta0", "A", "omega", "t_end"):
            if key in p:
                update[key] = float(p[key])
        if "family" in p:
            update["family"] = p["family"]
            update["family_values"] = ", ".join(f"{v:g}" for v in p["values"])
        else:
            update["family"] = "none"
        ok = self._apply(update)
        self.curves.caption.object = preset_caption(p)
        self.curves.show_preset(name if ok else None)  # its button pressed while it holds
        return ok

    def apply_settings(self, settings):
        """Set the session's settings ``settings`` (a guided tour step's) with one solve; no
        preset's button stays pressed."""
        self.curves.show_preset(None)
        return self._apply(settings)

    def _apply(self, settings):
        view_only = {k: v for k, v in settings.items() if k in VIEW_SETTINGS}
        inputs = {k: v for k, v in settings.items() if k not in VIEW_SETTINGS}
        self._busy = True
        try:
            self.state.param.update(**inputs)
        finally:
            self._busy = False
        ok = self._solve()
        if view_only:
            self.state.param.update(**view_only)
        self.curves.caption.object = ""
        return ok

    # --- the tabs built when first shown ------------------------------------------------------
    def build(self, attr):
        """The view of a lazy tab (``"lockmap"`` or ``"calibration"``), built now if it was
        not yet, and placed in its tab."""
        view = getattr(self, attr)
        if view is None:
            cls = {a: c for _, a, c in LAZY_TABS}[attr]
            # a view that needs more of the explorer than the state wires itself to it
            make = getattr(cls, "for_explorer", None)
            view = make(self) if make is not None else cls(self.state)
            setattr(self, attr, view)
            col = self._lazy_cols.get(attr)
            if col is not None:
                col.param.update(objects=[view.panel()], loading=False)
        return view

    def calibrate(self):
        """rpam.calibrate_h for the current settings (the calibration view, built if needed)."""
        return self.build("calibration").calibrate()

    @staticmethod
    def _tab_attr(index):
        return LAZY_TABS[index - 1][1] if index >= 1 else None

    def _on_tab(self, event):
        attr = self._tab_attr(event.new)
        if attr is not None:
            built = getattr(self, attr) is not None
            self.build(attr)
            if attr == "element" and built and self._element_stale:
                self._element_stale = False
                self.element.update(self._view, self.state.cursor)

    # --- errors and the session's end ---------------------------------------------------------
    def _on_callback_error(self, exc):
        """Panel's exception handler for this session: a log line, a message to this user,
        the last good plots kept (other sessions never see it)."""
        # Panel has logged the traceback of a failed widget callback (panel.reactive); other
        # callbacks (timeouts, onload) reach here unlogged, so their traceback goes at debug
        log.error("callback failed in a session, shown to its user: %s: %s", type(exc).__name__, exc)
        log.debug("the failed callback", exc_info=(type(exc), exc, exc.__traceback__))
        self._busy = False
        self.controls.show({"other": f"Something went wrong with this change ({type(exc).__name__}: "
                                     f"{exc}); the last good plots are kept. Change a setting to go on."})

    def _on_session_destroyed(self, session_context):
        self._release()

    def _release(self):
        """Session closed: drop the results and the plotted data held for it, and the
        entries Panel's link registry keeps for this session's widgets (drop_links)."""
        self._view = None
        gcpolicy.session_closed()
        if self.calibration is not None:
            self.calibration.release()
        if self.element is not None:
            self.element.release()
        if self.data is not None:
            self.data.release()
        self.lockmap = None
        self.controls.flow.release()
        self.curves.release()
        if self._tabs is not None:
            drop_links(self._tabs)

    # --- layout ---------------------------------------------------------------------------
    def served_in_steps(self, doc, title):
        """Put this explorer's layout in the session's document ``doc`` as ``servable`` does,
        a part at a time (a generator): the Explorer tab's sidebar, main column and preset
        bar filled :data:`SERVED_PART` objects per part (turns.servable_in_parts). The
        document then holds what ``servable`` makes, the same models."""
        yield from self._laid_out()
        yield
        tabs = self._tabs
        row = tabs[0]
        presets = self.curves.presets_layouts()
        yield from servable_in_parts(tabs, doc, title, [row, *row.objects, *presets], self.SERVED_PART)

    #: Objects added to a layout per part of :meth:`served_in_steps`.
    SERVED_PART = 3

    def __panel__(self):
        for _ in self._laid_out():
            pass
        return self._tabs

    def _laid_out(self):
        """The layout (``self._tabs``), made once, pausing (``yield``) between its parts."""
        if self._tabs is not None:
            return
        sidebar = self.controls.sidebar()
        yield
        main = self.curves.panel(self.controls, sidebar)
        if self.exercise is not None:  # the student's question above the plots (views/exercise.py)
            main.insert(1, self.exercise.panel())
        explorer = pn.Row(sidebar, main, sizing_mode="stretch_width")
        self.curves._outer = explorer  # the one-column layouts move the sidebar into the main column
        self.curves.arrange(self.state.layout)
        yield
        tabs = [("Explorer", explorer)]
        for title, attr, _ in LAZY_TABS:
            view = getattr(self, attr)
            # until its view is built, Panel's loading spinner (no Panel object of its own)
            col = (pn.Column(view.panel(), sizing_mode="stretch_width") if view is not None else
                   pn.Column(sizing_mode="stretch_width", min_height=200, loading=True))
            self._lazy_cols[attr] = col
            tabs.append((title, col))
        self._tabs = ExplorerTabs(*tabs, dynamic=False, sizing_mode="stretch_width", css_classes=["rpam-tabs"])
        self._tabs.param.watch(self._on_tab, "active")


def _call_or_log(ref, exc):
    handler = ref()
    if handler is None:  # the session is gone: only the log can hear it
        log.error("callback failed after its session closed", exc_info=(type(exc), exc, exc.__traceback__))
    else:
        handler(exc)
