"""The shareable URL: every setting of the view in the query string, and back.

Reading is defensive: a query string is input from anyone. Text that is not a number,
unknown keys, unknown names and over-long values are reported and skipped here;
numbers out of range (NaN, huge, negative ...) are passed on, and the solver's own
message about them is shown by the explorer, which then falls back to the default.
"""

from __future__ import annotations

import math
from urllib.parse import urlencode

#: Query keys holding one number, by explorer parameter.
NUMBERS = ("phi", "h", "theta0", "chi", "A", "omega", "gamma_dot", "rate", "angle", "gamma_amplitude",
           "t_end", "rotation", "dt", "window_lo", "window_hi")
#: Query keys holding a whole number, with its allowed range.
INTEGERS = {"cursor": (0, 200)}
#: Query keys holding one of a few words.
WORDS = ("flow", "shape", "duration", "method", "family", "x_axis", "layout")
#: Every key the explorer writes (and reads).
KEYS = ("models",) + NUMBERS + WORDS + ("values",) + tuple(INTEGERS)
MAX_TEXT = 500


def _text(raw):
    if isinstance(raw, (list, tuple)):
        raw = raw[-1] if raw else b""
    if isinstance(raw, bytes):
        raw = raw.decode("utf-8", errors="replace")
    return str(raw)


def _show(text):
    return repr(text if len(text) <= 40 else text[:40] + "…")


def parse_values(text):
    """A comma-separated list of numbers -> (tuple of float, error message or None)."""
    if len(text) > MAX_TEXT:
        return None, f"at most {MAX_TEXT} characters"
    parts = [p.strip() for p in text.replace(";", ",").split(",") if p.strip()]
    out = []
    for p in parts:
        try:
            v = float(p)
        except ValueError:
            return None, f"{_show(p)} is not a number"
        if not math.isfinite(v):
            return None, f"{_show(p)} is not a finite number"
        out.append(v)
    if not out:
        return None, "at least one value"
    return tuple(out), None


def read(args, objects):
    """Settings from ``pn.state.session_args`` (or any mapping of key -> text or list of bytes).

    ``objects`` maps each word key (and ``models``) to its allowed values.
    Returns ``(settings, messages)``; ``messages`` maps a key to what was wrong with it
    (``"url"`` for keys the explorer does not know).
    """
    settings, messages = {}, {}
    unknown = []
    for key, raw in dict(args).items():
        text = _text(raw)
        if key not in KEYS:
            unknown.append(key)
            continue
        if len(text) > MAX_TEXT:
            messages[key] = f"{key} from the link is longer than {MAX_TEXT} characters; default kept"
            continue
        if key in NUMBERS:
            try:
                v = float(text.strip())
            except ValueError:
                messages[key] = f"{key} = {_show(text)} from the link is not a number; default kept"
                continue
            if not math.isfinite(v):  # NaN and inf never reach a widget
                messages[key] = f"{key} = {_show(text)} from the link is not a finite number; default kept"
                continue
            settings[key] = v
        elif key in INTEGERS:
            lo, hi = INTEGERS[key]
            try:
                v = int(text.strip())
            except ValueError:
                messages[key] = f"{key} = {_show(text)} from the link is not a whole number; default kept"
                continue
            if not lo <= v <= hi:
                messages[key] = f"{key} = {v} from the link is not within {lo} … {hi}; default kept"
                continue
            settings[key] = v
        elif key in WORDS:
            if text in objects[key]:
                settings[key] = text
            else:
                messages[key] = (f"{key} = {_show(text)} from the link is not one of "
                                 f"{', '.join(objects[key])}; default kept")
        elif key == "models":
            names = [n.strip() for n in text.split(",") if n.strip()]
            bad = [n for n in names if n not in objects["models"]]
            settings["models"] = [n for n in objects["models"] if n in names]
            if bad:
                messages["models"] = (f"unknown model(s) {', '.join(_show(b) for b in bad[:5])} "
                                      f"from the link ignored; models are {', '.join(objects['models'])}")
        elif key == "values":
            vals, err = parse_values(text)
            if err:
                messages["values"] = f"values = {_show(text)} from the link: {err}; default kept"
            else:
                settings["values"] = text
    if unknown:
        shown = ", ".join(_show(k) for k in unknown[:5]) + (" …" if len(unknown) > 5 else "")
        messages["url"] = f"unknown link parameter(s) {shown} ignored"
    return settings, messages


def write(settings):
    """The query string ("?...") holding every setting, in a fixed order."""
    pairs = []
    for key in KEYS:
        v = settings[key]
        if key == "models":
            v = ",".join(v)
        elif key in NUMBERS:
            v = repr(float(v))
        elif key in INTEGERS:
            v = str(int(v))
        pairs.append((key, v))
    return "?" + urlencode(pairs, safe=",")
