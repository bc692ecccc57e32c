"""The hook that builds a Panel application's sessions in turns (serving/turns.py): Panel's
``Application.on_session_created`` wrapped so that its future first waits for its turn and
then runs the steps registered for the application, and Bokeh's ``WSHandler.on_message``
counted while it runs (a change being handled waits on its socket between its parts).
"""

from __future__ import annotations

from ..serving.turns import _handling, _run_steps, _steps, _turn

_MARK = "_rpam_turns_applied"


def build_in_turns():
    """Make every Panel application of this process create its sessions in turns (as
    :func:`turn`), each in the steps registered for its application (:func:`build_in_steps`)
    if any, and count the websocket messages being handled (:func:`_counted`). Idempotent;
    returns True once the hooks are in place."""
    from bokeh.server.views.ws import WSHandler
    from panel.io.application import Application

    if getattr(Application, _MARK, False):
        return True
    original = Application.on_session_created

    async def on_session_created(self, session_context):
        async with _turn() as loop:
            # Panel's hooks, then Bokeh's handlers: no suspension from here on ...
            result = await original(self, session_context)
            steps = _steps.get(self)
            if steps is not None:  # ... but between the steps of the build
                await _run_steps(loop, self, session_context, steps)
        # then (in Bokeh's create_session_if_needed) the app script, before the next turn
        return result

    on_session_created.__wrapped__ = original
    on_session_created.__doc__ = original.__doc__
    Application.on_session_created = on_session_created
    WSHandler.on_message = _counted(WSHandler.on_message)
    setattr(Application, _MARK, True)
    return True


def _counted(on_message):
    """Bokeh's handler of a websocket message (a fragment; Tornado awaits it before it reads
    the next), counted in ``_handling`` while it runs: a change being handled waits on its
    socket between its parts, and a build's next step should not go in there."""

    async def counted(self, fragment):
        _handling[0] += 1
        try:
            return await on_message(self, fragment)
        finally:
            _handling[0] -= 1

    counted.__wrapped__ = on_message
    counted.__doc__ = on_message.__doc__
    return counted


def is_applied():
    from panel.io.application import Application

    return bool(getattr(Application, _MARK, False))
