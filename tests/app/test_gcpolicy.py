"""The served process's garbage-collection policy (app/rpam_explorer/gcpolicy.py), run in a
fresh interpreter: freezing and unfreezing are process-wide and would touch pytest's own
objects."""

import subprocess
import sys
import textwrap
from pathlib import Path

APP = Path(__file__).resolve().parents[2] / "app"

SCRIPT = textwrap.dedent("""
    import gc, sys, weakref
    sys.path.insert(0, {app!r})
    from rpam_explorer.serving import gcpolicy

    gc.disable()  # no automatic collection between the steps below

    class Node:
        pass

    def garbage_cycle():
        a, b = Node(), Node()
        a.b, b.a = b, a
        return weakref.ref(a)  # only a weak reference left: the pair is cyclic garbage

    # off (tests that build an Explorer directly, any process but the server's): nothing
    gcpolicy.session_started()
    gcpolicy.session_closed(lambda delay, fn: sys.exit("scheduled while off"))
    assert gc.get_freeze_count() == 0

    gcpolicy.enable()
    left = garbage_cycle()  # what a closed session leaves: made before the freeze
    gcpolicy.session_started()
    assert gc.get_freeze_count() > 0
    gc.collect()
    assert left() is not None  # frozen: collections skip it (that is what makes them short)
    young = garbage_cycle()  # made after the freeze: collected as always
    gc.collect()
    assert young() is None

    calls = []
    gcpolicy.session_closed(lambda delay, fn: calls.append((delay, fn)) or "handle")
    gcpolicy.session_closed(lambda delay, fn: calls.append((delay, fn)))  # one is pending
    assert [d for d, _ in calls] == [gcpolicy.COLLECT_DELAY_S]
    assert calls[0][1]() >= 2  # the loop runs it: unfreeze, collect (the pair), freeze
    assert left() is None
    assert gc.get_freeze_count() > 0
    gcpolicy.session_closed(lambda delay, fn: calls.append((delay, fn)))
    assert len(calls) == 2  # after a collection, the next close schedules the next
    print("ok")
""")


def test_frozen_between_closes_and_collected_after_a_close():
    p = subprocess.run([sys.executable, "-c", SCRIPT.format(app=str(APP))],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.strip() == "ok", p.stderr


TRIM_SCRIPT = textwrap.dedent("""
    import gc, logging, sys
    sys.path.insert(0, {app!r})
    from rpam_explorer.serving import gcpolicy

    records = []
    logging.getLogger("bokeh.server.rpam_gcpolicy").addHandler(
        type("H", (logging.Handler,), {{"emit": lambda self, r: records.append(r.getMessage())}})())
    logging.getLogger("bokeh.server.rpam_gcpolicy").setLevel(logging.INFO)
    gcpolicy.enable()
    order = []
    real_collect = gc.collect
    gc.collect = lambda *a: order.append("collect") or real_collect(*a)
    gcpolicy.full_collection(trim=lambda: order.append("trim"))
    assert order == ["collect", "trim"], order  # the pages freed by the collection go back
    assert "free memory returned" in records[-1], records
    gc.collect = real_collect

    trim = gcpolicy._malloc_trim()
    if trim is not None:  # glibc: the real call runs and returns 0 or 1
        assert trim() in (0, 1)
        assert gcpolicy.full_collection() >= 0 and "free memory returned" in records[-1]
    # a C library without malloc_trim (musl, macOS): collected, nothing returned, no error
    gcpolicy._malloc_trim = lambda: None
    gcpolicy.full_collection()
    assert "kept (no malloc_trim)" in records[-1], records
    print("ok", "glibc" if trim is not None else "no-trim")
""")


def test_full_collection_returns_the_freed_pages_to_the_system():
    p = subprocess.run([sys.executable, "-c", TRIM_SCRIPT.format(app=str(APP))],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.startswith("ok"), p.stderr
    if sys.platform.startswith("linux") and "glibc" in " ".join(__import__("platform").libc_ver()):
        assert p.stdout.split()[1] == "glibc"  # on this system the trim must really be there
