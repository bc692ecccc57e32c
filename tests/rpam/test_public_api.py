"""rpam's public API is the recorded one: every name of ``rpam.__all__``, the signature of every
callable and of every class's public methods, the fields of its dataclasses and NamedTuples.

The record is ``tests/data/public_api.json``. After a deliberate change of the API, write it
anew and commit it with the change:

    python -m tests.rpam.test_public_api
"""

import ast
import dataclasses
import inspect
import json
from collections.abc import Mapping
from pathlib import Path

import rpam

RECORD = Path(__file__).parent / "data" / "public_api.json"


def _signature(obj):
    try:
        return str(inspect.signature(obj))
    except (TypeError, ValueError):
        return None


def _value(obj):
    """Numbers, strings and tuples of them are recorded by value; anything else by type."""
    if isinstance(obj, (bool, int, float, str)) or (
            isinstance(obj, tuple) and all(isinstance(v, (bool, int, float, str)) for v in obj)):
        return repr(obj)
    return None


def _class_entry(cls):
    entry = {"kind": "class", "signature": _signature(cls),
             "bases": [b.__name__ for b in cls.__bases__]}
    if dataclasses.is_dataclass(cls):
        entry["fields"] = [f.name for f in dataclasses.fields(cls)]
    if issubclass(cls, tuple) and hasattr(cls, "_fields"):
        entry["fields"] = list(cls._fields)
    members = {}
    for klass in reversed(cls.__mro__):
        if klass.__module__ == "builtins":
            continue
        for name, attr in vars(klass).items():
            if name.startswith("_") and not (name.startswith("__") and name.endswith("__")
                                             and name in ("__call__", "__iter__", "__len__")):
                continue
            if isinstance(attr, property):
                members[name] = "property"
            elif isinstance(attr, (staticmethod, classmethod)):
                members[name] = f"{type(attr).__name__}{_signature(attr.__func__)}"
            elif inspect.isfunction(attr):
                members[name] = f"method{_signature(attr)}"
            elif not callable(attr) and name not in entry.get("fields", ()):
                members[name] = f"attribute {type(attr).__name__}"
    entry["members"] = dict(sorted(members.items()))
    return entry


def public_api():
    """The live public API as plain data (what the record holds)."""
    api = {"__all__": list(rpam.__all__), "names": {}}
    for name in rpam.__all__:
        obj = getattr(rpam, name)
        if inspect.isclass(obj):
            entry = _class_entry(obj)
        elif callable(obj):
            entry = {"kind": "function", "signature": _signature(obj)}
        else:
            entry = {"kind": "data", "type": type(obj).__name__, "value": _value(obj)}
            if isinstance(obj, Mapping):
                entry["keys"] = [str(k) for k in obj]
        api["names"][name] = entry
    return api


def test_public_api_is_the_recorded_one():
    recorded = json.loads(RECORD.read_text("utf-8"))
    live = public_api()
    assert live["__all__"] == recorded["__all__"], (
        "rpam.__all__ changed (names or order): "
        f"added {sorted(set(live['__all__']) - set(recorded['__all__']))}, "
        f"removed {sorted(set(recorded['__all__']) - set(live['__all__']))}")
    changed = [n for n in recorded["names"] if live["names"].get(n) != recorded["names"][n]]
    assert not changed, (
        f"public API changed for {changed}: "
        + "; ".join(f"{n}: {recorded['names'][n]} -> {live['names'].get(n)}" for n in changed[:3])
        + " (if deliberate: python -m tests.rpam.test_public_api)")


def test_all_is_written_once_in_the_modules():
    """rpam.__all__ is the modules' ``__all__`` joined: rpam/__init__ star-imports exactly the
    modules of ``_PUBLIC_MODULES``, types no public name itself, and no name is in two modules."""
    tree = ast.parse(Path(rpam.__file__).read_text("utf-8"))
    starred = ["rpam." + node.module for node in tree.body
               if isinstance(node, ast.ImportFrom) and node.level == 1
               and any(a.name == "*" for a in node.names)]
    assert starred == [m.__name__ for m in rpam._PUBLIC_MODULES]
    typed = {c.value for node in ast.walk(tree) if isinstance(node, ast.List)
             for c in node.elts if isinstance(c, ast.Constant)}
    assert typed == {"__version__"}
    assert len(rpam.__all__) == len(set(rpam.__all__))
    for module in rpam._PUBLIC_MODULES:
        for name in module.__all__:
            assert getattr(module, name) is getattr(rpam, name), (module.__name__, name)


def test_public_names_come_from_the_package():
    """Every public callable and class is defined inside rpam (none is a re-export of numpy's)."""
    for name in rpam.__all__:
        obj = getattr(rpam, name)
        if inspect.isclass(obj) or inspect.isfunction(obj):
            assert obj.__module__.startswith("rpam"), (name, obj.__module__)


if __name__ == "__main__":
    RECORD.parent.mkdir(exist_ok=True)
    RECORD.write_text(json.dumps(public_api(), indent=1, sort_keys=False) + "\n", "utf-8")
    print(f"wrote {RECORD}")
