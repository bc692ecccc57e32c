"""Workarounds for Panel and Bokeh behaviour, per session, in one place.

Each function says in a paragraph what it works around and how we notice when the library
changes. They touch private attributes of Panel 1.x and Bokeh 3.x, checked on the locked
versions (constraints.txt, ``python tools/lock.py``): :data:`CHECKED_ON` lists every
workaround of this module and of the others with the Panel and Bokeh versions it was
checked on and the tests that fail when it stops working; tests/test_lock.py fails, naming
the ones to re-check, when the installed Panel or Bokeh is not the locked one. The
per-process fixes are elsewhere, one module each: TCP_NODELAY on the websocket (nodelay.py),
quiet closed connections (closed.py), Bokeh's property defaults computed once (defaults.py),
Panel's synced parameters read once per model made (synced.py), Panel's design modifiers
worked out once per component class (modifiers.py), a session's figures copied from one set
made per process (copies.py), the kept session's page rendered once (pages.py), panes whose
wrapping layout is made when first asked for (panes.py), four per-call imports of Bokeh and
Panel made once (hoisted.py), Bokeh's property checks off while a session is built in steps,
its conversions kept (unvalidated.py), the stylesheets served locally (offline.py), Bokeh's
unchanged inline-style rewrites skipped in the browser (browser.py), sessions built in turns
(turns.py), Panel's /components route guarded (serving.py).
"""

from __future__ import annotations

from typing import NamedTuple

import panel as pn
from panel.io import hold
from panel.io.state import set_curdoc


class Checked(NamedTuple):
    """One workaround: what it works around, where (``module:name``), the Panel and Bokeh
    versions its tests passed on, and those tests."""

    what: str
    where: str
    panel: str
    bokeh: str
    tests: tuple


#: Every workaround of Panel or Bokeh behaviour, checked on the locked versions. After a new
#: lock, run each one's tests on it, then write the lock's versions here.
CHECKED_ON = (
    Checked("the JS link registry keeps each closed session alive (panel.links.Callback.registry)",
            "rpam_explorer.patches.workarounds:drop_links", "1.9.6", "3.9.2",
            ("tests/app/test_faults.py::test_release_drops_the_link_registry_entries_of_the_session",
             "tests/app/test_memory.py::test_closed_sessions_release_their_explorer_and_figures")),
    Checked("the 50 ms debounce and the busy counter of browser changes (Syncable._debounce, _busy__ignore)",
            "rpam_explorer.patches.workarounds:no_debounce", "1.9.6", "3.9.2",
            ("tests/app/patches/test_workarounds.py::test_slider_changes_skip_panels_busy_counter",)),
    Checked("a change's messages queued behind the websocket's write lock (_change_event, "
            "_process_bokeh_event, panel.io.document._dispatch_msgs)",
            "rpam_explorer.patches.workarounds:one_message", "1.9.6", "3.9.2",
            ("tests/app/patches/test_workarounds.py::test_every_control_handles_its_browser_changes_and_clicks_held_when_free",
             "tests/app/test_serve.py::test_a_slider_change_reaches_the_page_as_one_message_with_its_text_box")),
    Checked("property defaults worked out on every read (bokeh PropertyDescriptor._get_default, "
            "HasProps.themed_values, HasProps._overridden_defaults, "
            "PropertyDescriptor.has_unstable_default), and every empty container default made "
            "with its model, read to be serialised and walked (HasProps.__init__, "
            "HasProps.query_properties_with_values, bokeh.model.util.visit_immediate_value_references), "
            "and each walk reading every property that may hold a model through its descriptor "
            "(bokeh.model.util.visit_value_and_its_immediate_references), and a data spec's check "
            "for a fixed value made anew for each value serialised (DataSpec.to_serializable), "
            "and each value given to a model being made set through the lookups and change "
            "notification of a model already made (HasProps.__setattr__, PropertyDescriptor.__set__)",
            "rpam_explorer.patches.defaults:cache_stable_defaults", "1.9.6", "3.9.2",
            ("tests/app/patches/test_defaults.py::test_cached_bokeh_defaults_serialise_the_same_document",
             "tests/app/patches/test_defaults.py::test_bokehs_theme_and_override_lookups_answer_as_bokehs_own",
             "tests/app/patches/test_defaults.py::test_empty_container_defaults_made_when_read_serialise_and_walk_as_bokehs_own",
             "tests/app/patches/test_defaults.py::test_a_walk_finds_the_models_bokehs_own_walk_finds_in_its_order",
             "tests/app/patches/test_defaults.py::test_data_spec_values_serialise_as_bokehs_own",
             "tests/app/patches/test_defaults.py::test_values_given_to_a_model_being_made_are_set_as_bokehs_setattr_sets_them")),
    Checked("the synced parameters of a Panel object listed anew for each of its parameters "
            "as its Bokeh model is made (panel.reactive.Syncable._init_params, _synced_params)",
            "rpam_explorer.patches.synced:synced_params_once", "1.9.6", "3.9.2",
            ("tests/app/patches/test_synced.py::test_panels_init_params_read_once_give_panels_values",)),
    Checked("the design's modifiers of a component worked out, the theme's stylesheet paths "
            "resolved on the file system, for every component made (panel.theme.base.Design._get_modifiers)",
            "rpam_explorer.patches.modifiers:modifiers_once_per_class", "1.9.6", "3.9.2",
            ("tests/app/patches/test_modifiers.py::test_design_modifiers_once_per_class_are_panels",)),
    Checked("Bokeh's property checks (bokeh.core.property.bases.Property._should_validate, "
            "prepare_value's alternatives) off while a session is built in steps",
            "rpam_explorer.patches.unvalidated:steps_unvalidated", "1.9.6", "3.9.2",
            ("tests/app/patches/test_unvalidated.py::test_a_session_built_without_bokehs_validation_is_the_same_document",
             "tests/app/test_document.py::test_a_session_built_in_steps_is_the_session_built_at_once")),
    Checked("CDN stylesheets while a session's dist_url is unset (Document._template_variables, "
            "panel.io.resources.RESOURCE_MODE)",
            "rpam_explorer.patches.offline:pin_local_resources", "1.9.6", "3.9.2",
            ("tests/browser/test_offline_concurrent.py::test_sessions_opened_together_make_no_external_request",)),
    Checked("two tracebacks for an update to a closed websocket (holoviz/panel#3341)",
            "rpam_explorer.patches.closed:quiet_closed_connections", "1.9.6", "3.9.2",
            ("tests/app/test_faults.py::test_closed_connection_errors_are_one_line_and_others_pass_through",
             "tests/app/test_faults.py::test_closed_hook_needs_a_loop_and_installs_on_a_running_one")),
    Checked("assertions on a detached session (bokeh WSHandler.on_close, ProtocolHandler.handle)",
            "rpam_explorer.patches.closed:tolerate_detached_sessions", "1.9.6", "3.9.2",
            ("tests/app/test_faults.py::test_on_close_of_a_connection_whose_session_is_gone_drops_it_quietly",
             "tests/app/test_faults.py::test_a_message_handled_after_its_connection_lost_the_session_is_dropped_quietly",
             "tests/browser/test_reliability.py::test_a_client_leaving_mid_update_leaves_the_server_serving")),
    Checked("Nagle's algorithm on the websockets (bokeh WSHandler.open)",
            "rpam_explorer.patches.nodelay:apply_nodelay", "1.9.6", "3.9.2",
            ("tests/app/test_serve.py::test_nodelay_hook_is_idempotent_and_wraps_bokehs_handler",
             "tests/browser/test_browser.py::test_the_server_sets_tcp_nodelay_on_its_websockets")),
    Checked("unchanged inline style sheets rewritten on every repaint (BokehJS core/dom "
            "InlineStyleSheet._update)",
            "rpam_explorer.patches.browser:SAME_TEXT_SKIP", "1.9.6", "3.9.2",
            ("tests/browser/test_browser.py::test_updates_repaint_without_rebuilding_legends_or_styles",)),
    Checked("a slider's value worked out from the handle's position, off its step by round-off "
            "(Widget._process_property_change)",
            "rpam_explorer.patches.workarounds:slider_on_step", "1.9.6", "3.9.2",
            ("tests/app/patches/test_workarounds.py::test_a_slider_value_off_its_step_by_round_off_is_put_on_it",
             "tests/browser/test_browser.py::test_slider_move_changes_the_plotted_data")),
    Checked("a session's build run in one go as soon as its websocket connects, ahead of the "
            "changes of sessions already open (panel.io.application.Application.on_session_created, "
            "_set_session_prefix, state._thread_id_; bokeh WSHandler.on_message; the asyncio "
            "loop's _ready queue)",
            "rpam_explorer.patches.turns:build_in_turns", "1.9.6", "3.9.2",
            ("tests/app/test_turns.py::test_the_hook_wraps_panels_application_once_and_delays_its_session_creation",
             "tests/app/test_turns.py::test_builds_wait_for_the_changes_already_waiting_and_go_one_at_a_time_in_order",
             "tests/app/test_turns.py::test_a_build_in_steps_runs_between_the_changes_and_a_failed_one_leaves_the_script_a_clean_document",
             "tests/app/test_turns.py::test_a_build_waits_for_a_message_being_handled_while_it_waits_on_its_socket",
             "tests/app/test_serve.py::test_each_page_gets_a_session_of_its_own_built_from_its_link",
             "tests/app/test_serve.py::test_main_applies_the_nodelay_hook_before_serving")),
    Checked("every Bokeh model of a session's figures made through the property machinery "
            "(HasProps.__init__, PropertyDescriptor.__set__), copied instead from one set per process "
            "(HasProps._property_values, _unstable_default_values, PropertyValueContainer._register_owner, "
            "the callback managers' and HasDocumentRef's instance state)",
            "rpam_explorer.patches.copies:copied", "1.9.6", "3.9.2",
            ("tests/app/patches/test_copies.py::test_a_sessions_figures_are_a_copy_that_shares_nothing_mutable",
             "tests/app/patches/test_copies.py::test_figures_copied_or_made_afresh_serialise_the_same_document")),
    Checked("the page of the kept session rendered anew for every GET "
            "(panel.io.server.server_html_page_for_session, DocHandler.get with --reuse-sessions)",
            "rpam_explorer.patches.pages:keep_pages", "1.9.6", "3.9.2",
            ("tests/app/test_serve.py::test_pages_of_the_kept_session_are_rendered_once_each_with_its_own_token",
             "tests/app/test_serve.py::test_served_pages_differ_only_in_their_token_and_element_ids",
             "tests/app/test_serve.py::test_each_page_gets_a_session_of_its_own_built_from_its_link")),
    Checked("every pane making its wrapping layout when made and copying its size parameters to it "
            "(panel PaneBase.__init__: default_layout, PaneBase._sync_layoutable, PaneBase.layout)",
            "rpam_explorer.patches.panes:LayoutWhenAsked", "1.9.6", "3.9.2",
            ("tests/app/patches/test_panes.py::test_panes_make_their_layout_when_first_asked_with_panels_parameters",
             "tests/app/patches/test_panes.py::test_a_sessions_panes_make_no_layout_and_the_document_is_panels")),
    Checked("the Bokeh pane walking every model of its figure for the figure's id in CustomJS code "
            "(panel Bokeh._get_model), skipped for the explorer's figures, whose callbacks name no model",
            "rpam_explorer.patches.panes:Figure", "1.9.6", "3.9.2",
            ("tests/app/patches/test_panes.py::test_every_figure_of_every_view_is_shown_by_a_pane_whose_callbacks_name_no_model",
             "tests/app/patches/test_panes.py::test_a_sessions_panes_make_no_layout_and_the_document_is_panels")),
    Checked("four functions importing a name on every call (bokeh Property.prepare_value, make_id, "
            "is_DataModel; panel _config.__getattribute__)",
            "rpam_explorer.patches.hoisted:hoist_imports", "1.9.6", "3.9.2",
            ("tests/app/patches/test_hoisted.py::test_hoisted_imports_give_what_the_libraries_own_functions_give",
             "tests/app/patches/test_hoisted.py::test_a_session_built_with_the_imports_hoisted_is_the_same_document")),
    Checked("a layout's Bokeh models made in one get_root, or with a walk of the document per "
            "change (bokeh DocumentModelManager._push_freeze, panel Panel._batch_update, "
            "Viewable._preprocess)",
            "rpam_explorer.serving.turns:servable_in_parts", "1.9.6", "3.9.2",
            ("tests/app/test_document.py::test_a_session_built_in_steps_is_the_session_built_at_once",)),
    Checked("the /components route importing any module a URL names (ComponentResourceHandler.parse_url_path)",
            "rpam_explorer.patches.components:guard_component_route", "1.9.6", "3.9.2",
            ("tests/app/test_serve.py::test_components_route_imports_no_module_named_by_a_client",)),
)


def served():
    """True inside a served session (not in tests that build an Explorer directly)."""
    return pn.state.curdoc is not None and pn.state.curdoc.session_context is not None


def busy_write_lock():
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


def drop_links(root):
    """Forget the JS links Panel registered for the widgets under ``root``.

    ``panel.links.Callback.registry`` is a class-level WeakKeyDictionary keyed by widget; a
    link's value holds its target, which (through its watchers) can hold the source and this
    Explorer again (Panel's EditableFloatSlider, which the sidebar used before its
    BoxSliders, registered such a jscallback on its own text box; the time cursor's link to
    the element view's slider is one now): the value keeps its weak key alive, so without
    this every closed session stayed in memory for the life of the process (found by benchmarks/soak.py; tests/app/test_memory.py; tests/app/test_faults.py checks the entries go).
    """
    from panel.links import Callback

    for obj in root.select():
        Callback.registry.pop(obj, None)


def no_debounce(widget):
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
    for w in parts(widget):
        w._debounce = 0
        w._busy__ignore = [*type(w)._busy__ignore, "value", "value_throttled"]


def decimals(x):
    """Decimal places of ``x`` as written (0.05 -> 2, 0.5 -> 1, 90.0 -> 0, 1e-05 -> 5)."""
    text = repr(float(x))
    if "e" in text:
        mantissa, exp = text.split("e")
        return max(0, decimals(float(mantissa)) - int(exp))
    digits = text.split(".")[1].rstrip("0")
    return len(digits)


def on_step(value, start, step):
    """``value`` moved onto the slider's grid ``start + n * step``, written with the
    grid's decimals (34.49999999999999 -> 34.5, 1.9500000000000002 -> 1.95); a value off
    the grid by more than round-off (1e-9 of a step) is returned as it is."""
    if value is None or not step:
        return value
    n = round((value - start) / step)
    snapped = round(start + n * step, max(decimals(start), decimals(step)))
    return snapped if abs(snapped - value) <= 1e-9 * abs(step) else value


def slider_on_step(widget):
    """The values a :class:`~.controls.BoxSlider`'s slider sends from the browser, moved onto
    its step grid (:func:`on_step`).

    The page's slider (noUiSlider in BokehJS) works a value out from the handle's position
    in per cent of the range: one keyboard step of φ from 35 (0.5 to 90 by 0.5) sent
    34.49999999999999, and θ_T⁰ 44.49999999999997, which the solve then used and the text
    box, the link and the CSV showed. Panel hands the browser's value to the widget in
    ``_process_property_change`` (private, Panel 1.x); here it is wrapped per instance on the
    slider part, so the text box, where a user types any value, is left alone. If a later
    Panel drops the method, values pass as before."""
    s = getattr(widget, "slider", None)
    handle = getattr(s, "_process_property_change", None)
    if handle is None:
        return

    def process(msg):
        msg = handle(msg)
        for key in ("value", "value_throttled"):
            if isinstance(msg.get(key), float):
                msg[key] = on_step(msg[key], s.start, s.step)
        return msg

    s._process_property_change = process


def parts(widget):
    """A widget and the widgets it is made of (a :class:`~.controls.BoxSlider`'s slider and box)."""
    return [widget] + [getattr(widget, a) for a in ("slider", "box") if hasattr(widget, a)]


def one_message(widget):
    """Everything one browser change or click of ``widget`` changes leaves in one message,
    sent the moment the websocket is free.

    Panel handles a browser change in ``_change_event`` (a click in ``_process_bokeh_event``)
    while Bokeh is still writing its "OK" reply to the browser's message: the websocket's
    write lock is held, so each message made then is queued and retried after a 10 ms sleep
    (``panel.io.document._dispatch_msgs``). A BoxSlider's slider change also
    sets its text box (one such message) before the solve publishes the plots (another).
    Here the handling waits for the lock (the reply is written within a few milliseconds of
    the patch arriving) and runs under one ``hold`` of the document: the text box and the
    plots go out together, at once. Each message costs the server its serialisation over
    all of the session's models (~2 ms with 50 sessions open, measured with
    benchmarks/load.py). Private methods of Panel 1.x, wrapped per instance; if a later
    Panel drops them, changes are handled as before. Applied to the widget and its parts
    (:func:`parts`), as :func:`no_debounce` is."""
    for w in parts(widget):
        for name in ("_change_event", "_process_bokeh_event"):
            handle = getattr(w, name, None)
            if handle is not None:
                setattr(w, name, held_when_free(handle))


def held_when_free(handle):
    """``handle(doc, *args)`` under one hold of ``doc``, once its websocket is free."""

    def held(doc, *args):
        lock = busy_write_lock()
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
