"""Measured series: a test's theta_T(t) or i(t) read from CSV, checked row by row.

The file is a CSV with the columns ``t_s`` and ``theta_T_deg`` or ``i_deg`` (optionally
``sigma_deg``, each point's standard uncertainty); other columns are ignored, so the output
of ``rpam solve`` (with noise added) reads as a measured series. The loading (the flow and
its parameters) comes from the file's rpam metadata (``# flow: rpam``, ``# A_per_s: ...``)
when it has it, else from keyword arguments spelled as in :func:`rpam.solve`; keywords win
over the metadata. Angles in degrees, times in seconds.
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from .._solving.flows import _FLOW_KEYWORDS, FLOWS, build_flow
from .._solving.result import _KEY_TO_PARAM, _parse_value, read_only
from .._solving.validate import LIMITS, ParameterError

__all__ = ["read_measured", "Measured"]

#: Largest number of data rows of a measured series (the largest n_points of a solve).
MAX_MEASURED_ROWS = 200_001
#: Largest measured file or upload [bytes], checked before it is read.
MAX_MEASURED_BYTES = 20_000_000
#: The keyword arguments of :func:`rpam.solve` that describe the loading (the flow).
LOADING_KEYWORDS = ("flow",) + _FLOW_KEYWORDS
#: The model parameters a file's metadata may carry (defaults of the fixed values of a fit).
SETTING_KEYS = ("phi", "h", "theta0", "chi")
#: Largest |value| of an angle column [deg] (thousands of turns; beyond it a number is garbage).
MAX_ANGLE = 1.0e6
_COLUMNS = {"theta_T": "theta_T_deg", "i": "i_deg"}


@dataclass(frozen=True, eq=False)
class Measured:
    """A measured series, checked, with the loading it was measured under.

    Build one with :func:`rpam.read_measured` (a file, its text or uploaded bytes) or
    :meth:`Measured.from_arrays`.

    Attributes
    ----------
    t : ndarray
        Times [s], t >= 0, strictly increasing.
    values : ndarray
        The measured angle [deg]: theta_T or i, as ``kind`` says.
    kind : {"theta_T", "i"}
        What ``values`` holds: the major principal stress axis theta_T or the
        deviation i = theta_D - theta_T.
    sigma : ndarray or None
        Each point's standard uncertainty [deg], > 0; None when not given (a fit then
        estimates one common sigma).
    loading : Mapping
        The flow: ``flow`` and its keyword arguments of :func:`rpam.solve` (``A`` [1/s],
        ``omega`` [rad/s], ``gamma_dot`` [1/s], ...), None where the flow has none.
    theta_D : ndarray
        The principal strain-rate axis of the loading at ``t`` [deg], eq (7).
    settings : Mapping
        Model parameters the file's metadata recorded (``phi`` [deg], ``h`` [-], ``theta0``
        [deg], ``chi`` [deg], ``model``); a fit uses them for the parameters it holds fixed
        unless told otherwise. Empty for data without rpam metadata.
    source : str
        The file name, or a name given for text (``"<text>"`` when none).
    meta : Mapping
        Every metadata line of the file, ``key -> value`` (text).
    """

    t: np.ndarray
    values: np.ndarray
    kind: str
    sigma: np.ndarray | None
    loading: Mapping[str, Any]
    theta_D: np.ndarray
    settings: Mapping[str, Any] = field(default_factory=dict)
    source: str = "<arrays>"
    meta: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self):
        for name in ("t", "values", "sigma", "theta_D"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, read_only(v, float))
        for name in ("loading", "settings", "meta"):
            object.__setattr__(self, name, MappingProxyType(dict(getattr(self, name))))

    @property
    def n(self) -> int:
        """Number of points."""
        return int(self.t.size)

    @property
    def column(self) -> str:
        """The CSV column of ``values``: ``theta_T_deg`` or ``i_deg``."""
        return _COLUMNS[self.kind]

    @property
    def theta_T(self) -> np.ndarray:
        """The measured theta_T [deg] (from i as theta_D - i when i was measured)."""
        return self.values if self.kind == "theta_T" else self.theta_D - self.values

    @property
    def i(self) -> np.ndarray:
        """The measured deviation i = theta_D - theta_T [deg]."""
        return self.values if self.kind == "i" else self.theta_D - self.values

    def columns(self) -> dict[str, np.ndarray]:
        """The data as CSV columns by header name (``t_s``, the measured column,
        ``sigma_deg`` when given, ``theta_D_deg``)."""
        cols = {"t_s": self.t, self.column: self.values}
        if self.sigma is not None:
            cols["sigma_deg"] = self.sigma
        cols["theta_D_deg"] = self.theta_D
        return cols

    @classmethod
    def from_arrays(cls, t, *, theta_T=None, i=None, sigma=None, source="<arrays>", **loading):
        """A measured series from arrays, checked as :func:`rpam.read_measured` checks a file.

        Parameters
        ----------
        t : array_like
            Times [s], t >= 0, strictly increasing.
        theta_T, i : array_like, optional
            The measured theta_T or i [deg] (exactly one of them).
        sigma : float or array_like, optional
            Standard uncertainty [deg] of every point (one number or one per point), > 0.
        source : str
            A name for messages.
        **loading
            The flow as in :func:`rpam.solve`: ``flow`` (default ``"rpam"``), ``A``,
            ``omega``, ``gamma_dot``, ``rate``, ``angle``, ``gamma_amplitude``, ``shape``,
            ``flow_file``.

        Returns
        -------
        Measured

        Raises
        ------
        ParameterError
            One line naming the first bad value (its index) and what is allowed.
        """
        if (theta_T is None) == (i is None):
            raise ParameterError("theta_T, i", None, "exactly one of theta_T and i")
        kind = "theta_T" if theta_T is not None else "i"
        y = np.asarray(theta_T if theta_T is not None else i, dtype=float).ravel()
        t = np.asarray(t, dtype=float).ravel()
        if y.shape != t.shape:
            raise ParameterError(kind, f"<{y.size} values>", f"one value per time (here {t.size} times)")
        if sigma is not None:
            s = np.asarray(sigma, dtype=float).ravel()
            if s.size == 1:
                s = np.full(t.shape, float(s[0]))
            if s.shape != t.shape:
                raise ParameterError("sigma", f"<{s.size} values>", f"one number, or one per time ({t.size})")
            sigma = s
        arr = np.column_stack([t, y] + ([sigma] if sigma is not None else []))
        names = ["t_s", _COLUMNS[kind]] + (["sigma_deg"] if sigma is not None else [])
        _check_rows(arr, names, lambda k: f"index {k}",
                    lambda allowed, detail="": ParameterError("data", source, allowed, detail))
        _check_loading_keys(loading)
        fl, _, flow_p = _build(loading, float(t[-1]))
        return cls(t=t, values=y, kind=kind, sigma=sigma, loading=_loading_of(flow_p, fl),
                   theta_D=np.degrees(fl.theta_D(t)), source=source)


def _check_loading_keys(loading):
    unknown = sorted(set(loading) - set(LOADING_KEYWORDS))
    if unknown:
        raise ParameterError(unknown[0], loading[unknown[0]], "a loading keyword of rpam.solve: "
                             + ", ".join(LOADING_KEYWORDS))


def _loading_of(flow_p, fl):
    out = {"flow": fl.name}
    out.update({k: flow_p.get(k) for k in _FLOW_KEYWORDS})
    out["flow_file_sha256"] = flow_p.get("flow_file_sha256")
    return out


def _build(loading, t_last):
    """Validate the loading (ParameterError as rpam.solve gives) and the data's span."""
    given = {k: v for k, v in loading.items() if k != "flow" and k != "flow_file_sha256"}
    flow = loading.get("flow") or "rpam"
    if not isinstance(flow, str):
        raise ParameterError("flow", flow, "a flow name of rpam: " + ", ".join(FLOWS)
                             + " (a fit integrates by the compiled kernels)")
    from .._solving.solve import DEFAULTS

    fl, name, p = build_flow(flow, defaults=DEFAULTS, isochoric=True, **given)
    fl.check_t_end(t_last)
    return fl, name, p


# --- reading ------------------------------------------------------------------------------
def _short(text, n=40):
    return repr(text if len(text) <= n else text[:n] + "...")


def _label(source, name):
    if name is not None:
        return str(name)
    if isinstance(source, (str, os.PathLike)) and not (isinstance(source, str) and ("\n" in source or not source)):
        return os.fspath(source)
    return "<text>"


def _read_bytes(source, label):
    """The raw bytes of a path, text or bytes, with the size cap checked before reading."""
    too_big = f"at most {MAX_MEASURED_BYTES / 1e6:g} MB ({MAX_MEASURED_BYTES} bytes)"
    if isinstance(source, (bytes, bytearray, memoryview)):
        data = bytes(source)
        if len(data) > MAX_MEASURED_BYTES:
            raise ParameterError("data", label, too_big, f"it has {len(data)} bytes")
        return data, None
    if isinstance(source, str) and ("\n" in source or not source):
        if len(source) > MAX_MEASURED_BYTES:
            raise ParameterError("data", label, too_big, f"it has {len(source)} characters")
        return source.encode("utf-8"), None
    if not isinstance(source, (str, os.PathLike)):
        raise ParameterError("data", source, "a file name, the CSV text, bytes, or rpam.Measured")
    p = os.fspath(source)
    if not isinstance(p, str) or not p:
        raise ParameterError("data", source, "a file name (str or path)")
    if any(ord(ch) < 32 or ord(ch) == 127 for ch in p):
        raise ParameterError("data", label, "a file name without control characters")
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise ParameterError("data", label, "an existing file", "no such file") from None
    except OSError as exc:
        raise ParameterError("data", label, "a readable file", exc.strerror or str(exc)) from None
    if stat.S_ISDIR(st.st_mode):
        raise ParameterError("data", label, "a file, not a directory")
    if not stat.S_ISREG(st.st_mode):
        raise ParameterError("data", label, "a regular file", "a device, pipe or socket")
    if st.st_size > MAX_MEASURED_BYTES:
        raise ParameterError("data", label, too_big, f"it has {st.st_size} bytes")
    try:
        with open(p, "rb") as fh:
            data = fh.read(MAX_MEASURED_BYTES + 1)
    except OSError as exc:
        raise ParameterError("data", label, "a readable file", exc.strerror or str(exc)) from None
    if len(data) > MAX_MEASURED_BYTES:
        raise ParameterError("data", label, too_big, "it grew while being read")
    return data, os.path.dirname(os.path.abspath(p))


def _check_rows(arr, names, where, error):
    """The checks of every row: finite numbers, t >= 0 strictly increasing, sigma > 0, caps.
    ``where(k)`` names row k; ``error(allowed, detail)`` makes the ParameterError."""
    def first(bad, allowed, what):
        k = int(np.argmax(bad))
        raise error(allowed, f"{where(k)}: {what(k)}")

    n = arr.shape[0]
    if n > MAX_MEASURED_ROWS:
        raise error(f"at most {MAX_MEASURED_ROWS} rows", f"it has {n}")
    finite = np.isfinite(arr)
    if not finite.all():
        first(~finite.all(axis=1), "finite numbers", lambda k: ", ".join(
            f"{names[c]} = {float(arr[k, c])!r}" for c in range(arr.shape[1]) if not finite[k, c]))
    t = arr[:, 0]
    t_max = LIMITS["t_end"][1]
    first_bad = (t < 0) | (t > t_max)
    if first_bad.any():
        first(first_bad, f"0 <= t_s <= {t_max:g} [s]", lambda k: f"t_s = {float(t[k])!r}")
    if n > 1 and not np.all(np.diff(t) > 0.0):
        bad = np.concatenate(([False], ~(np.diff(t) > 0.0)))
        first(bad, "t_s strictly increasing [s]", lambda k: f"t_s = {float(t[k])!r} after {float(t[k - 1])!r}")
    big = np.abs(arr[:, 1]) > MAX_ANGLE
    if big.any():
        first(big, f"|{names[1]}| <= {MAX_ANGLE:g} [deg]", lambda k: f"{names[1]} = {float(arr[k, 1])!r}")
    if arr.shape[1] > 2:
        s = arr[:, 2]
        bad = ~(s > 0)
        if bad.any():
            first(bad, "sigma_deg > 0 [deg]", lambda k: f"sigma_deg = {float(s[k])!r}")
    if n < 2:
        raise error("at least 2 rows of data", f"it has {n}")


def _header_column(header, line, column, err):
    """The measured column of a header (checked at once: a file of garbage fails at line 1)."""
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise err("each column once", f"line {line}: {dup[0]!r} appears twice")
    if "t_s" not in header:
        raise err("a column t_s [s]", f"the header (line {line}) reads {_short(','.join(header))}")
    want = _COLUMNS.get(column) if column else next((c for c in _COLUMNS.values() if c in header), None)
    if want is None or want not in header:
        raise err(f"a column {want}" if want else "a column theta_T_deg or i_deg [deg]",
                  f"the header (line {line}) reads {_short(','.join(header))}")
    return want


def read_measured(source, *, column=None, name=None, **loading) -> Measured:
    """Read and check a measured series: a CSV file, its text, or uploaded bytes.

    The CSV has a header line with ``t_s`` and ``theta_T_deg`` or ``i_deg``, and optionally
    ``sigma_deg``; other columns are ignored. Lines starting with '#' before the header are
    metadata (``# key: value``, as rpam writes them), after it comments. The loading comes
    from the metadata (``flow``, ``A_per_s``, ``omega_rad_per_s``, ... as ``rpam solve``
    writes them) when present, updated by ``loading``; a ``flow`` keyword replaces the
    metadata's loading as a whole. A table flow's file named by the metadata is looked for
    as given, then beside the data file, and must have the SHA-256 the metadata recorded.

    Parameters
    ----------
    source : str, path-like, bytes or Measured
        A file name; the CSV text itself (a str containing a newline); or the bytes of an
        upload. A :class:`Measured` is returned as it is.
    column : {"theta_T", "i"}, optional
        Which measured angle to read when the file has both (default: theta_T).
    name : str, optional
        The name messages give the data (an upload's file name).
    **loading
        The flow as in :func:`rpam.solve`: ``flow``, ``A`` [1/s], ``omega`` [rad/s],
        ``gamma_dot`` [1/s], ``rate`` [1/s], ``angle`` [deg], ``gamma_amplitude`` [-],
        ``shape``, ``flow_file``. Without metadata or keywords: the rpam field with the
        section 4 settings (A = 0.04 pi 1/s, omega = 0.1 pi rad/s).

    Returns
    -------
    Measured
        The checked series with its loading and theta_D at its times.

    Raises
    ------
    ParameterError
        One line naming the data, the first failing row (and its line in the file) and
        what is allowed. The checks: at most :data:`MAX_MEASURED_BYTES` (before reading);
        text (UTF-8, no NUL byte); a header with ``t_s`` and a measured column; the same
        number of fields in every row; numbers, finite, in the used columns; t_s >= 0 and
        strictly increasing; sigma_deg > 0; 2 to :data:`MAX_MEASURED_ROWS` rows.

    Examples
    --------
    >>> m = read_measured("t_s,theta_T_deg\\n0,45\\n1,40\\n2,37\\n")
    >>> m.n, m.kind, m.loading["flow"]
    (3, 'theta_T', 'rpam')
    """
    if isinstance(source, Measured):
        return source
    label = _label(source, name)
    if column is not None and column not in _COLUMNS:
        raise ParameterError("column", column, "one of theta_T, i")
    _check_loading_keys(loading)
    data, folder = _read_bytes(source, label)
    nul = data.find(b"\0")
    if nul >= 0:
        line = data.count(b"\n", 0, nul) + 1
        raise ParameterError("data", label, "a text file, not binary", f"line {line} holds a NUL byte")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise ParameterError("data", label, "a text file (UTF-8), not binary",
                             f"line {line}: byte {exc.start} is not UTF-8") from None

    def err(allowed, detail=""):
        return ParameterError("data", label, allowed, detail)

    meta: dict[str, str] = {}
    header = None
    rows: list[list[str]] = []
    lines: list[int] = []
    for lineno, raw in enumerate(text.split("\n"), 1):
        s = raw.strip()
        if not s:
            continue
        if s[0] == "#":
            if header is None:
                key, sep, value = s[1:].strip().partition(":")
                if sep and key.strip():
                    meta.setdefault(key.strip(), value.strip())
            continue
        if header is None:
            header = [f.strip() for f in s.split(",")]
            header_line = lineno
            want = _header_column(header, header_line, column, err)
            continue
        if len(rows) >= MAX_MEASURED_ROWS:
            raise err(f"at most {MAX_MEASURED_ROWS} rows", f"row {len(rows) + 1} (line {lineno}) is one more")
        fields_ = s.split(",")
        if len(fields_) != len(header):
            raise err(f"{len(header)} comma-separated fields per row, as the header",
                      f"row {len(rows) + 1} (line {lineno}) has {len(fields_)}")
        rows.append(fields_)
        lines.append(lineno)
    if header is None:
        raise err("a CSV with a header line t_s,theta_T_deg (or i_deg)[,sigma_deg]",
                  "it has no header line" if text.strip() else "it is empty")
    kind = "theta_T" if want == "theta_T_deg" else "i"
    names = ["t_s", want] + (["sigma_deg"] if "sigma_deg" in header else [])
    idx = [header.index(c) for c in names]
    arr = np.empty((len(rows), len(names)))
    for k, row in enumerate(rows):
        for c, j in enumerate(idx):
            tok = row[j].strip()
            if not tok:
                raise err("a number in every row", f"row {k + 1} (line {lines[k]}): {names[c]} is empty")
            try:
                if "_" in tok:
                    raise ValueError
                arr[k, c] = float(tok)
            except ValueError:
                raise err("numbers in every row", f"row {k + 1} (line {lines[k]}): {names[c]} = "
                          f"{_short(tok)} is not a number") from None
    lines_a = np.array(lines, dtype=int)
    _check_rows(arr, names, lambda k: f"row {k + 1} (line {lines_a[k]})", err)

    # --- the loading: metadata, then the keywords -----------------------------------------
    settings: dict[str, Any] = {}
    from_meta: dict[str, Any] = {}
    for key, value in meta.items():
        param = _KEY_TO_PARAM.get(key)
        if param is None:
            continue
        try:
            v = _parse_value(param, value)
        except ValueError:
            raise err(f"a number in the metadata line {key}", f"it reads {_short(value)}") from None
        if param in SETTING_KEYS:
            settings[param] = v
        elif param in _FLOW_KEYWORDS or param == "flow_file_sha256":
            from_meta[param] = v
    if "model" in meta:
        settings["model"] = meta["model"]
    if "flow" in meta and "flow" not in loading:
        given = {"flow": meta["flow"], **{k: v for k, v in from_meta.items() if v is not None}}
        given.update(loading)
    else:
        given = dict(loading)
    want_sha = given.pop("flow_file_sha256", None) if "flow" not in loading else None
    ff = given.get("flow_file")
    if ff is not None and "flow_file" not in loading and folder is not None and isinstance(ff, str):
        beside = os.path.join(folder, ff)
        if not os.path.isabs(ff) and not os.path.exists(ff) and os.path.exists(beside):
            given["flow_file"] = beside
    fl, _, flow_p = _build(given, float(arr[-1, 0]))
    if want_sha and getattr(fl, "sha256", want_sha) != want_sha:
        raise ParameterError("flow_file", fl.path, f"the table the data's metadata records (SHA-256 {want_sha})",
                             f"its SHA-256 is {fl.sha256}")
    return Measured(
        t=arr[:, 0], values=arr[:, 1], kind=kind, sigma=arr[:, 2] if len(names) > 2 else None,
        loading=_loading_of(flow_p, fl), theta_D=np.degrees(fl.theta_D(arr[:, 0])),
        settings=settings, source=label, meta=meta,
    )
