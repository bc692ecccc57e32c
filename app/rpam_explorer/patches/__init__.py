"""Every patch of Panel and Bokeh the explorer makes, registered in :data:`PATCHES`, and the
one gate that decides which are in use in this process.

The modules here replace or wrap private functions of those libraries (a last resort, each
for a measured cost or a correctness fix). Each entry of :data:`PATCHES` says what the patch
works around, the private names it touches, the upstream issue or PR where there is one, the
Panel and Bokeh versions it was checked on (its tests passed there), its tests, and its
measured share of a served session's server CPU and why it is kept (:data:`MEASURED`).

Which are in use (:func:`active`), decided once per process:

- ``RPAM_PATCHES=auto`` (the default): a patch is used only where the installed Panel and
  Bokeh are a pair it was checked on; elsewhere the library's own behaviour is kept;
- ``RPAM_PATCHES=off``: none at all, the per-session ones included (stock Panel and Bokeh);
- ``RPAM_PATCHES=on``: every patch, whatever the versions (for checking a new lock);
- ``RPAM_PATCHES_SKIP=name,name``: these left out (names from :data:`PATCHES`; for measuring
  what each one buys).

A bad value is a :class:`PatchesConfigError` (one line naming the setting, its value and what
is allowed; the serve commands exit with status 2).

A *process* patch replaces attributes of a library: :func:`install` installs those in use once
per process (``serving.main`` for the commands; for a plain ``panel serve``, its ``--setup``
script ``serving/setup.py``, or else the first session). Each declares the attributes it
replaces (``replaces``); before its install runs they are recorded, and if the install raises,
every one is put back as it was (none half-installed), the patch is marked not in use, and
the server logs one line. A *session* patch (a pane class, a per-widget wrapper, a step of a
session's build) is used where the explorer makes those things, if :func:`active` says so.
The server logs one line per process saying how many are in use and why the others are not.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import logging
import os
from dataclasses import dataclass, replace

# a child of Bokeh's logger, so that the server's log shows it next to Bokeh's own lines
log = logging.getLogger("bokeh.server.rpam_patches")

#: The Panel and Bokeh versions the patches were checked on: the lock (constraints.txt).
LOCK = ("1.9.6", "3.9.2")
MODES = ("auto", "off", "on")


class PatchesConfigError(ValueError):
    """A bad RPAM_PATCHES or RPAM_PATCHES_SKIP; the message is one line."""


@dataclass(frozen=True)
class Patch:
    """One patch of Panel or Bokeh (see the module's docstring)."""

    name: str
    works_around: str
    #: The private names of Panel, Bokeh or BokehJS it touches.
    touches: tuple
    #: The upstream issue or PR ("holoviz/panel#3341"), or "none filed".
    upstream: str
    #: The (Panel, Bokeh) version pairs its tests passed on.
    checked_on: tuple
    tests: tuple
    #: Its code, "module:name" (a module of this package, or a full module name).
    where: str
    #: "process": ``where`` installs it once per process; "session": used where sessions are built.
    scope: str = "session"
    #: What a process patch's install replaces: "module:Owner.attribute" or "module:attribute".
    replaces: tuple = ()
    #: Its measured share of a served session's server CPU (a fraction), None until measured.
    share: float | None = None
    #: Why it is kept: "speed" (its share is at least KEEP_SHARE) or what it fixes.
    kept_for: str = ""


def _t(*names):
    return tuple(names)


_APP = "tests/app/"
_P = "tests/app/patches/"

#: Every patch, in the order a process installs them.
PATCHES = (
    Patch("nodelay", "Nagle's algorithm on the websockets: a reply waits for the browser's delayed ACK "
          "(~40 ms on loopback)", _t("bokeh WSHandler.open"), "none filed (tornado's public set_nodelay, "
          "tornadoweb/tornado#755)", (LOCK,),
          (_APP + "test_serve.py::test_nodelay_hook_is_idempotent_and_wraps_bokehs_handler",
           "tests/browser/test_browser.py::test_the_server_sets_tcp_nodelay_on_its_websockets"),
          "nodelay:apply_nodelay", "process",
          ("bokeh.server.views.ws:WSHandler.open", "bokeh.server.views.ws:WSHandler._rpam_nodelay_applied")),
    Patch("defaults", "property defaults worked out on every read, every empty container default made with "
          "its model, read to be serialised and walked, each walk reading every property through its "
          "descriptor, a data spec's fixed-value check made anew per value, and each value given to a model "
          "being made set through the lookups and notification of a model already made",
          _t("bokeh PropertyDescriptor._get_default", "HasProps.themed_values", "HasProps._overridden_defaults",
             "PropertyDescriptor.has_unstable_default", "HasProps.__init__", "HasProps.query_properties_with_values",
             "bokeh.model.util.visit_immediate_value_references",
             "bokeh.model.util.visit_value_and_its_immediate_references", "DataSpec.to_serializable",
             "PropertyDescriptor._get/_set_value", "HasProps._property_values", "_unstable_default_values"),
          "bokeh/bokeh#15321, #15322, #15354, #15355 (branch-4.0: defaults made only when read)", (LOCK,),
          (_P + "test_defaults.py::test_cached_bokeh_defaults_serialise_the_same_document",
           _P + "test_defaults.py::test_bokehs_theme_and_override_lookups_answer_as_bokehs_own",
           _P + "test_defaults.py::test_empty_container_defaults_made_when_read_serialise_and_walk_as_bokehs_own",
           _P + "test_defaults.py::test_a_walk_finds_the_models_bokehs_own_walk_finds_in_its_order",
           _P + "test_defaults.py::test_data_spec_values_serialise_as_bokehs_own",
           _P + "test_defaults.py::test_values_given_to_a_model_being_made_are_set_as_bokehs_setattr_sets_them"),
          "defaults:cache_stable_defaults", "process",
          ("bokeh.core.property.descriptors:PropertyDescriptor._get_default",
           "bokeh.core.property.descriptors:PropertyDescriptor.has_unstable_default",
           "bokeh.core.has_props:HasProps.themed_values", "bokeh.core.has_props:HasProps._overridden_defaults",
           "bokeh.core.has_props:HasProps.__init__", "bokeh.core.has_props:HasProps.query_properties_with_values",
           "bokeh.model.util:visit_immediate_value_references",
           "bokeh.model.util:visit_value_and_its_immediate_references",
           "bokeh.core.property.dataspec:DataSpec.to_serializable")),
    Patch("synced", "the synced parameters of a Panel object listed anew for each of its parameters as its "
          "Bokeh model is made", _t("panel Syncable._init_params", "Syncable._synced_params"), "none filed",
          (LOCK,), (_P + "test_synced.py::test_panels_init_params_read_once_give_panels_values",),
          "synced:synced_params_once", "process", ("panel.reactive:Syncable._init_params",)),
    Patch("modifiers", "the design's modifiers of a component worked out, the theme's stylesheet paths "
          "resolved on the file system, for every component made", _t("panel Design._get_modifiers"),
          "none filed", (LOCK,), (_P + "test_modifiers.py::test_design_modifiers_once_per_class_are_panels",),
          "modifiers:modifiers_once_per_class", "process", ("panel.theme.base:Design._get_modifiers",)),
    Patch("turns", "a session's build run in one go as soon as its websocket connects, ahead of the changes "
          "of sessions already open", _t("panel Application.on_session_created", "Application._set_session_prefix",
                                         "state._thread_id_", "bokeh WSHandler.on_message", "asyncio loop._ready"),
          "none filed", (LOCK,),
          (_APP + "test_turns.py::test_the_hook_wraps_panels_application_once_and_delays_its_session_creation",
           _APP + "test_turns.py::test_builds_wait_for_the_changes_already_waiting_and_go_one_at_a_time_in_order",
           _APP + "test_turns.py::test_a_build_in_steps_runs_between_the_changes_and_a_failed_one_leaves_the_script_a_clean_document",
           _APP + "test_turns.py::test_a_build_waits_for_a_message_being_handled_while_it_waits_on_its_socket",
           _APP + "test_serve.py::test_each_page_gets_a_session_of_its_own_built_from_its_link"),
          "turns:build_in_turns", "process",
          ("panel.io.application:Application.on_session_created", "panel.io.application:Application._rpam_turns_applied",
           "bokeh.server.views.ws:WSHandler.on_message")),
    Patch("pages", "the page of the kept session rendered anew for every GET with --reuse-sessions",
          _t("panel.io.server.server_html_page_for_session", "DocHandler.get"), "none filed", (LOCK,),
          (_APP + "test_serve.py::test_pages_of_the_kept_session_are_rendered_once_each_with_its_own_token",
           _APP + "test_serve.py::test_served_pages_differ_only_in_their_token_and_element_ids"),
          "pages:keep_pages", "process", ("panel.io.server:server_html_page_for_session",)),
    Patch("hoisted", "two functions that import a name on every call (bokeh is_DataModel, panel "
          "_config.__getattribute__)", _t("bokeh.core.has_props.is_DataModel", "panel.config._config.__getattribute__",
                                          "_config._globals", "_config._parameter_set", "_session_config"),
          "none filed", (LOCK,),
          (_P + "test_hoisted.py::test_hoisted_imports_give_what_the_libraries_own_functions_give",
           _P + "test_hoisted.py::test_a_session_built_with_the_imports_hoisted_is_the_same_document"),
          "hoisted:hoist_imports", "process",
          ("bokeh.core.has_props:is_DataModel", "bokeh.document.document:is_DataModel",
           "panel.config:_config.__getattribute__")),
    Patch("detached", "assertions (tracebacks in the log) on a websocket closing, or a message arriving, after "
          "its session was discarded", _t("bokeh WSHandler.on_close", "ProtocolHandler.handle", "connection._session"),
          "none filed (holoviz/panel#3769 handles the close of a live session)", (LOCK,),
          ("tests/app/test_faults.py::test_on_close_of_a_connection_whose_session_is_gone_drops_it_quietly",
           "tests/app/test_faults.py::test_a_message_handled_after_its_connection_lost_the_session_is_dropped_quietly",
           "tests/browser/test_reliability.py::test_a_client_leaving_mid_update_leaves_the_server_serving"),
          "closed:tolerate_detached_sessions", "process",
          ("bokeh.server.views.ws:WSHandler.on_close", "bokeh.server.protocol_handler:ProtocolHandler.handle")),
    Patch("components", "the /components route importing any module a URL names before it checks anything",
          _t("panel ComponentResourceHandler.parse_url_path"), "none filed (the route: holoviz/panel#3284)", (LOCK,),
          (_APP + "test_serve.py::test_components_route_imports_no_module_named_by_a_client",),
          "components:guard_component_route", "process",
          ("panel.io.server:ComponentResourceHandler.parse_url_path",)),
    Patch("closed", "two tracebacks for an update to a websocket the browser has closed",
          _t("the event loop's exception handler (tornado WebSocketClosedError in Panel's send task)"),
          "holoviz/panel#3341", (LOCK,),
          ("tests/app/test_faults.py::test_closed_connection_errors_are_one_line_and_others_pass_through",
           "tests/app/test_faults.py::test_closed_hook_needs_a_loop_and_installs_on_a_running_one"),
          "closed:quiet_closed_connections"),
    Patch("copies", "every Bokeh model of a session's figures made through the property machinery; copied "
          "instead from one set per process", _t("HasProps._property_values", "_unstable_default_values",
                                                 "PropertyValueContainer._register_owner",
                                                 "the callback managers' and HasDocumentRef's instance state"),
          "bokeh/bokeh#15322 (branch-4.0: model construction ~80 % faster)", (LOCK,),
          (_P + "test_copies.py::test_a_sessions_figures_are_a_copy_that_shares_nothing_mutable",
           _P + "test_copies.py::test_figures_copied_or_made_afresh_serialise_the_same_document"),
          "copies:copied"),
    Patch("panes", "every pane making its wrapping layout when made and copying its size parameters to it",
          _t("panel PaneBase.__init__ (default_layout)", "PaneBase._sync_layoutable", "PaneBase.layout"),
          "none filed", (LOCK,),
          (_P + "test_panes.py::test_panes_make_their_layout_when_first_asked_with_panels_parameters",
           _P + "test_panes.py::test_a_sessions_panes_make_no_layout_and_the_document_is_panels"),
          "panes:LayoutWhenAsked"),
    Patch("unvalidated", "Bokeh's property checks of the values a session's build sets, the same for every session",
          _t("bokeh Property._should_validate", "Property.prepare_value (alternatives)"),
          "holoviz/panel#8547 (Panel turns Bokeh's validation off outside --dev)", (LOCK,),
          (_P + "test_unvalidated.py::test_a_session_built_without_bokehs_validation_is_the_same_document",
           _APP + "test_document.py::test_a_session_built_in_steps_is_the_session_built_at_once"),
          "unvalidated:steps_unvalidated"),
    Patch("in_parts", "a layout's Bokeh models made in one get_root, or with a walk of the document per change",
          _t("bokeh DocumentModelManager._push_freeze/_pop_freeze", "panel Panel._batch_update",
             "Viewable._preprocess"), "holoviz/panel#8547 (Panel freezes the document while adding models)",
          (LOCK,), (_APP + "test_document.py::test_a_session_built_in_steps_is_the_session_built_at_once",),
          "rpam_explorer.serving.turns:servable_in_parts"),
    Patch("offline", "CDN stylesheets while a session's dist_url is unset (sessions opened together)",
          _t("Document._template_variables", "panel.io.resources.RESOURCE_MODE"), "holoviz/panel#7073", (LOCK,),
          ("tests/browser/test_offline_concurrent.py::test_sessions_opened_together_make_no_external_request",),
          "offline:pin_local_resources"),
    Patch("notebook", "CDN stylesheets for the explorer inline in a notebook with inline resources",
          _t("panel Tabs._render_model", "Document._template_variables"),
          "holoviz/panel#8707, #8708 (the same for components added later)", (LOCK,),
          (_P + "test_notebook.py::test_the_rendered_document_names_the_jupyter_server_when_inline",),
          "notebook:ExplorerTabs"),
    Patch("browser", "unchanged inline style sheets rewritten on every repaint (in the browser)",
          _t("BokehJS core/dom InlineStyleSheet._update"), "none filed", (LOCK,),
          ("tests/browser/test_browser.py::test_updates_repaint_without_rebuilding_legends_or_styles",),
          "browser:install"),
    Patch("drop_links", "the JS link registry keeping each closed session alive",
          _t("panel.links.Callback.registry"), "none filed", (LOCK,),
          ("tests/app/test_faults.py::test_release_drops_the_link_registry_entries_of_the_session",
           "tests/app/test_memory.py::test_closed_sessions_release_their_explorer_and_figures"),
          "workarounds:drop_links"),
    Patch("no_debounce", "the 50 ms debounce and the process-wide busy counter of browser changes",
          _t("panel Syncable._debounce", "_busy__ignore"), "none filed", (LOCK,),
          (_P + "test_workarounds.py::test_slider_changes_skip_panels_busy_counter",),
          "workarounds:no_debounce"),
    Patch("one_message", "a change's messages queued behind the websocket's write lock, one message each",
          _t("panel Syncable._change_event", "_process_bokeh_event", "panel.io.document._dispatch_msgs",
             "the connection's write_lock"), "none filed", (LOCK,),
          (_P + "test_workarounds.py::test_every_control_handles_its_browser_changes_and_clicks_held_when_free",
           _APP + "test_serve.py::test_a_slider_change_reaches_the_page_as_one_message_with_its_text_box"),
          "workarounds:one_message"),
    Patch("slider_on_step", "a slider's value worked out from the handle's position, off its step by round-off",
          _t("panel Widget._process_property_change"), "none filed", (LOCK,),
          (_P + "test_workarounds.py::test_a_slider_value_off_its_step_by_round_off_is_put_on_it",
           "tests/browser/test_browser.py::test_slider_move_changes_the_plotted_data"),
          "workarounds:slider_on_step"),
)
#: A patch that only buys speed is kept where it buys at least this share of a session's CPU.
KEEP_SHARE = 0.03

#: Each patch's measured worth: (share, kept for). The share: a served session's server CPU
#: with that patch alone off against all on, (off - on) / on, for 40 sessions opened at once,
#: the median of alternating rounds of ``python benchmarks/patch_share.py --rounds 3
#: --sessions 40`` on the lock (2026-12-24, 2 cores; all on: 0.048-0.061 s a session; stock,
#: RPAM_PATCHES=off: 0.249-0.289 s, +419 %). Rounds of one patch spread by about +-10 %
#: on this shared machine, so a share under 10 % is a median of small differences; the
#: patches kept for what they fix buy no CPU and were measured only to show that they cost
#: none (their shares are within that noise; from the first, two-round run).
MEASURED = {
    "nodelay": (0.03, "latency: Nagle's algorithm held each update's last segment ~40 ms"),
    "defaults": (2.00, "speed"),
    "synced": (0.051, "speed"),
    "modifiers": (0.074, "speed"),
    "turns": (-0.142, "latency: the students already in keep working while a class opens "
                      "(changes p95 within 4x their alone p50 while 40 open; 12 s before)"),
    "pages": (0.142, "speed"),
    "hoisted": (0.099, "speed (median of five rounds over two runs: -9 to +15 %)"),
    "detached": (-0.071, "correctness: assertion tracebacks for a session closed mid-message"),
    "components": (-0.027, "security: Panel's /components route imports any module a URL names"),
    "closed": (-0.018, "correctness: two tracebacks for an update to a closed websocket"),
    "copies": (0.286, "speed"),
    "panes": (0.045, "speed"),
    "unvalidated": (0.104, "speed"),
    "in_parts": (-0.058, "latency: a session built in steps of ~15 ms between the other sessions' changes"),
    "offline": (-0.112, "correctness: CDN stylesheets (no network in a lecture room) for sessions opened together"),
    "notebook": (0.012, "correctness: CDN stylesheets in a notebook with inline resources"),
    "browser": (0.018, "latency: the browser rewriting unchanged style sheets on every repaint (a slider "
                       "change with / without it, 4x CPU throttle: p50 0.82-0.94, main-thread tasks 0.89-1.03; "
                       "unthrottled p50 0.94, tasks 0.93; benchmarks/latency.py --skip-patch browser, 2026-12-24)"),
    "drop_links": (0.008, "correctness: the link registry keeping each closed session alive (memory)"),
    "no_debounce": (-0.044, "latency: Panel's 50 ms debounce of every browser change"),
    "one_message": (-0.014, "latency: a change's messages queued behind the websocket's write lock"),
    "slider_on_step": (-0.049, "correctness: a slider value off its step by round-off"),
}
PATCHES = tuple(replace(p, share=MEASURED[p.name][0], kept_for=MEASURED[p.name][1]) for p in PATCHES)
BY_NAME = {p.name: p for p in PATCHES}

_MISSING = object()
#: This process's decision: {"mode", "versions", "skip", "active": {name: bool}, "why": {name: reason}}.
_state: dict = {}


def versions():
    """The installed (Panel, Bokeh) versions."""
    return importlib.metadata.version("panel"), importlib.metadata.version("bokeh")


def settings(environ=None):
    """(mode, skipped names) from RPAM_PATCHES and RPAM_PATCHES_SKIP. Raises PatchesConfigError."""
    environ = os.environ if environ is None else environ
    raw = environ.get("RPAM_PATCHES", "")
    mode = raw.strip().lower() or "auto"
    if mode not in MODES:
        raise PatchesConfigError(f"RPAM_PATCHES = {raw!r} is not allowed: one of {', '.join(MODES)} (default auto)")
    raw_skip = environ.get("RPAM_PATCHES_SKIP", "")
    skip = tuple(s.strip() for s in raw_skip.split(",") if s.strip())
    unknown = [s for s in skip if s not in BY_NAME]
    if unknown:
        raise PatchesConfigError(f"RPAM_PATCHES_SKIP = {raw_skip!r} is not allowed: {', '.join(unknown)} "
                                 f"{'is' if len(unknown) == 1 else 'are'} no patch; the patches are "
                                 f"{', '.join(BY_NAME)}")
    return mode, skip


def decide(environ=None, installed=None):
    """Decide, once per process, which patches are used (not installing any); returns the
    decision. ``environ`` and ``installed`` ((Panel, Bokeh) versions): for tests."""
    if _state:
        return _state
    mode, skip = settings(environ)
    pair = tuple(installed) if installed is not None else versions()
    active, why = {}, {}
    for p in PATCHES:
        if mode == "off":
            active[p.name], why[p.name] = False, "off"
        elif p.name in skip:
            active[p.name], why[p.name] = False, "skipped"
        elif mode == "on" or pair in p.checked_on:
            active[p.name], why[p.name] = True, "on" if pair not in p.checked_on else "checked"
        else:
            active[p.name], why[p.name] = False, "unchecked"
    _state.update(mode=mode, skip=skip, versions=pair, active=active, why=why, installed=False, reported=False)
    return _state


def active(name):
    """True when the patch ``name`` is in use in this process (a process patch: installed)."""
    state = _state or decide()
    return state["active"][name]


def _resolve(spec):
    """(owner, attribute) of "module:Owner.attribute" or "module:attribute"."""
    module, _, path = spec.partition(":")
    owner = importlib.import_module(module)
    *chain, attr = path.split(".")
    for part in chain:
        owner = getattr(owner, part)
    return owner, attr


def _target(module):
    """The module of a ``where``: under this package, or a full name."""
    return importlib.import_module(module if module.startswith("rpam_explorer.") else f"{__name__}.{module}")


def install_one(patch, install=None):
    """Install the process patch ``patch``: record what it declares it replaces, run its
    install (``install``, default its ``where``), and if that raises put every recorded
    attribute back as it was and log one line. Returns True once installed."""
    saved = []
    try:
        for spec in patch.replaces:
            owner, attr = _resolve(spec)
            saved.append((owner, attr, vars(owner).get(attr, _MISSING)))
        if install is None:
            module, _, name = patch.where.partition(":")
            install = getattr(_target(module), name)
        install()
    except Exception as exc:  # never fatal: the library as it was, the patch not in use
        for owner, attr, old in reversed(saved):
            if old is _MISSING:
                if attr in vars(owner):
                    delattr(owner, attr)
            elif vars(owner).get(attr, _MISSING) is not old:
                setattr(owner, attr, old)
        log.warning("patch %s not installed (%s: %s); stock behaviour kept", patch.name, type(exc).__name__, exc)
        return False
    return True


def install(environ=None, installed=None):
    """Install this process's process patches in use (once per process; later calls return at
    once). Returns the decision (:func:`decide`)."""
    state = decide(environ, installed)
    if state["installed"]:
        return state
    state["installed"] = True
    for p in PATCHES:
        if p.scope == "process" and state["active"][p.name]:
            if not install_one(p):
                state["active"][p.name], state["why"][p.name] = False, "failed"
    return state


def summary(state=None):
    """The one line that says which patches this process uses, and why not the others."""
    state = state or decide()
    panel_v, bokeh_v = state["versions"]
    why = list(state["why"].values())
    n = len(PATCHES)
    line = f"Panel {panel_v}, Bokeh {bokeh_v}: {sum(state['active'].values())} of {n} patches active"
    reasons = [("unchecked", "not checked on these versions (stock behaviour)"),
               ("off", "off (RPAM_PATCHES=off: stock behaviour)"), ("skipped", "left out (RPAM_PATCHES_SKIP)"),
               ("failed", "failed to install (stock behaviour)")]
    for key, text in reasons:
        k = why.count(key)
        if k:
            names = ", ".join(name for name, w in state["why"].items() if w == key)
            line += f"; {k} {text}" + (f": {names}" if key in ("skipped", "failed") else "")
    if why.count("on"):
        line += f"; {why.count('on')} forced on (RPAM_PATCHES=on) where not checked"
    return line


def report():
    """Log :func:`summary` once per process (from a session, when the server's log is set up)."""
    state = _state or decide()
    if not state["reported"]:
        state["reported"] = True
        log.info("%s", summary(state))


def reset():
    """Forget this process's decision (for tests; installed patches stay installed)."""
    _state.clear()
