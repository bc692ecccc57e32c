"""Sessions built in turns (app/rpam_explorer/turns.py): one build at a time per process, each
after the callbacks already waiting on the event loop and the messages being handled, in the
steps its application registered. Not timed: the order of what runs."""

from __future__ import annotations

import asyncio
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "app"))

from rpam_explorer.serving import turns  # noqa: E402
from rpam_explorer.patches import turns as turns_hook  # noqa: E402

from .._threads import run_in_thread  # noqa: E402


async def _change(order, name, steps):
    """A change handled in ``steps`` steps of the loop (as a websocket message is: read,
    applied, solved, written), each step a separate callback."""
    for k in range(steps):
        order.append(f"{name}.{k}")
        await asyncio.sleep(0)


async def _build(order, name, then=None):
    await turns.turn()
    order.append(f"build {name}")  # the synchronous build, right after the turn
    if then is not None:
        then()


def test_builds_wait_for_the_changes_already_waiting_and_go_one_at_a_time_in_order():
    order = []

    async def main():
        extra = []
        # a change that arrives while build a runs (scheduled by it) is handled before build b
        later = lambda: extra.append(asyncio.ensure_future(_change(order, "late", 4)))  # noqa: E731
        builds = [asyncio.ensure_future(_build(order, "a", later)),
                  asyncio.ensure_future(_build(order, "b")), asyncio.ensure_future(_build(order, "c"))]
        change = asyncio.ensure_future(_change(order, "early", 3))
        await asyncio.gather(*builds, change)
        await asyncio.gather(*extra)

    run_in_thread(main, 60)
    assert order == ["early.0", "early.1", "early.2", "build a", "late.0", "late.1", "late.2", "late.3",
                     "build b", "build c"], order


def test_without_turns_the_builds_would_go_first():
    """What the turns change: the same tasks, building at once, handle the change last."""
    order = []

    async def build(name):
        order.append(f"build {name}")

    async def main():
        await asyncio.gather(*(asyncio.ensure_future(build(n)) for n in "abc"),
                             asyncio.ensure_future(_change(order, "early", 3)))

    run_in_thread(main, 60)
    assert order[:3] == ["build a", "build b", "build c"], order


def test_a_loop_that_is_never_idle_delays_a_build_by_at_most_max_yields(monkeypatch):
    monkeypatch.setattr(turns, "MAX_YIELDS", 20)
    order = []

    async def spin():  # always ready: the loop is never idle while it runs
        for k in range(200):
            order.append(k)
            await asyncio.sleep(0)

    async def main():
        spinner = asyncio.ensure_future(spin())
        await _build(order, "a")
        await spinner

    run_in_thread(main, 60)
    at = order.index("build a")
    assert 10 <= at <= 25, at  # built after about MAX_YIELDS of the spinner's steps, long before its end


def test_a_loop_whose_ready_queue_cannot_be_read_yields_a_few_times(monkeypatch):
    monkeypatch.setattr(turns, "_others_ready", lambda loop: None)
    order = []

    async def main():
        await asyncio.gather(_build(order, "a"), _change(order, "early", 10))

    run_in_thread(main, 60)
    assert order.index("build a") == turns.FALLBACK_YIELDS, order


def test_each_event_loop_has_its_own_turns():
    """asyncio's Lock belongs to one loop: a second loop in the same process (the tests' own
    servers in threads) gets its own, and a loop's lock goes with the loop."""
    for _ in range(3):
        order = []
        run_in_thread(lambda: _build(order, "a"), 60)
        assert order == ["build a"]


def test_the_hook_wraps_panels_application_once_and_delays_its_session_creation(monkeypatch):
    from bokeh.document import Document
    from panel.io.application import Application
    from panel.io.state import state

    # Panel's own creation hooks (a server started earlier in this process registers some)
    # need a whole session; what is checked here is only when the creation runs
    monkeypatch.setattr(state, "_on_session_created_internal", [])
    monkeypatch.setattr(state, "_on_session_created", [])

    assert turns_hook.build_in_turns() and turns_hook.is_applied()
    hooked = Application.on_session_created
    assert turns_hook.build_in_turns() and Application.on_session_created is hooked  # wrapped once
    order = []

    class Context:  # what Panel's hook reads of a session context
        _document = Document()

    async def create(on_session_created):
        await on_session_created(Application(), Context())
        order.append("created")

    async def main(on_session_created):
        await asyncio.gather(_change(order, "early", 2), create(on_session_created))

    run_in_thread(lambda: main(hooked), 60)
    assert order == ["early.0", "early.1", "created"], order  # after the change already waiting
    order.clear()
    run_in_thread(lambda: main(hooked.__wrapped__), 60)  # Panel's own: created in the middle of the change
    assert order == ["early.0", "created", "early.1"], order


def test_a_build_in_steps_runs_between_the_changes_and_a_failed_one_leaves_the_script_a_clean_document(
        monkeypatch, caplog):
    """The steps registered for an application run after its hooks, one per turn of the
    loop's idle callbacks; a step that raises is logged, the document is cleared, and the
    creation goes on (Bokeh then runs the script, which builds the session at once)."""
    from bokeh.document import Document
    from bokeh.models import Div
    from panel.io.application import Application
    from panel.io.state import state

    monkeypatch.setattr(state, "_on_session_created_internal", [])
    monkeypatch.setattr(state, "_on_session_created", [])
    turns_hook.build_in_turns()
    app = Application()
    order = []

    class Context:
        def __init__(self):
            self._document = Document()
            self.server_context = None  # Panel's session prefix: none outside a server

    late = []

    def steps(ctx, fail_at=None):
        for k in range(3):
            if k == fail_at:
                raise RuntimeError("step failed")
            ctx._document.add_root(Div(text=f"part {k}"))
            order.append(f"step {k}")
            if k == 0:  # a change that arrives during the first step
                late.append(asyncio.ensure_future(_change(order, "late", 2)))
            yield

    async def main(ctx):
        await asyncio.gather(_change(order, "early", 5), Application.on_session_created(app, ctx))
        await asyncio.gather(*late)

    turns.build_in_steps(app, steps)
    ctx = Context()
    run_in_thread(lambda: main(ctx), 60)
    # the change already waiting first, then the steps, with the change that came meanwhile
    # handled between two of them
    assert order == ["early.0", "early.1", "early.2", "early.3", "early.4", "step 0", "late.0", "late.1",
                     "step 1", "step 2"], order
    assert [r.text for r in ctx._document.roots] == ["part 0", "part 1", "part 2"]
    order.clear()
    late.clear()
    turns.build_in_steps(app, lambda c: steps(c, fail_at=2))
    ctx = Context()
    with caplog.at_level("ERROR"):
        run_in_thread(lambda: main(ctx), 60)
    assert "step 1" in order and ctx._document.roots == []
    assert "building a session in steps failed" in caplog.text
    turns._steps.pop(app)


def test_a_build_waits_for_a_message_being_handled_while_it_waits_on_its_socket():
    """A change being handled waits on its socket between its parts (nothing is ready on the
    loop then): the next build step waits for its end, not only for the ready queue to empty."""
    from bokeh.server.views.ws import WSHandler

    assert turns_hook.build_in_turns()
    assert WSHandler.on_message.__wrapped__ is not None  # Bokeh's handler, counted
    order = []

    async def handler(self, fragment):
        order.append("message start")
        await asyncio.sleep(0.002)  # the reply being written: nothing else ready meanwhile
        order.append("message end")

    counted = turns_hook._counted(handler)

    async def main():
        message = asyncio.ensure_future(counted(None, "fragment"))
        await asyncio.sleep(0)
        assert turns._handling[0] == 1
        await _build(order, "a")
        await message
        assert turns._handling[0] == 0

    run_in_thread(main, 60)
    assert order == ["message start", "message end", "build a"], order


def test_a_message_that_stays_in_hand_holds_a_build_off_only_a_few_waits(monkeypatch):
    """A client that reads its replies slowly keeps its message in hand: a build waits for
    it at most HANDLING_WAITS times per step, then goes on."""
    monkeypatch.setattr(turns, "HANDLING_WAITS", 3)
    order = []
    release = []

    async def handler(self, fragment):
        order.append("message start")
        await release[0]  # never set until the build is done
        order.append("message end")

    counted = turns_hook._counted(handler)

    async def main():
        release.append(asyncio.get_running_loop().create_future())
        message = asyncio.ensure_future(counted(None, "fragment"))
        await asyncio.sleep(0)
        await _build(order, "a")
        release[0].set_result(None)
        await message

    run_in_thread(main, 60)
    assert order == ["message start", "build a", "message end"], order
