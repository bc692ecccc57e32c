"""Immutable results with named arrays, and the one CSV format of rpam (CLI, app, reproduction).

Angles are degrees in every result field and CSV column; times are seconds.
"""

from __future__ import annotations

import io
import os
import shlex
from dataclasses import dataclass, field, fields, replace
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from .validate import EULER_STABILITY_LIMIT

__all__ = ["Result", "BatchResult", "read_csv"]

#: Parameter -> (metadata key with its unit, CLI flag). The flows' parameters after
#: gamma_dot are written only where the flow has them (the other flows' CSVs are unchanged);
#: flow_file_sha256 is recorded beside the table's file name, with no flag.
PARAM_COLUMNS = {
    "phi": ("phi_deg", "--phi"),
    "h": ("h", "--h"),
    "theta0": ("theta0_deg", "--theta0"),
    "A": ("A_per_s", "--A"),
    "omega": ("omega_rad_per_s", "--omega"),
    "gamma_dot": ("gamma_dot_per_s", "--gamma-dot"),
    "rate": ("rate_per_s", "--rate"),
    "angle": ("angle_deg", "--angle"),
    "gamma_amplitude": ("gamma_amplitude", "--gamma-amplitude"),
    "shape": ("shape", "--shape"),
    "flow_file": ("flow_file", "--flow-file"),
    "flow_file_sha256": ("flow_file_sha256", None),
    "t_end": ("t_end_s", "--t-end"),
    "n_points": ("n_points", "--n-points"),
    "dt": ("dt_s", "--dt"),
    "chi": ("chi_deg", "--chi"),
}
_KEY_TO_PARAM = {v[0]: k for k, v in PARAM_COLUMNS.items()}
#: The flows' parameters written only where set, and those that are text.
_FLOW_ONLY = ("rate", "angle", "gamma_amplitude", "shape", "flow_file", "flow_file_sha256")
_TEXT = ("shape", "flow_file", "flow_file_sha256")

_COMMON = ("t_s", "theta_D_deg", "theta_E_deg", "E_alpha", "E_beta")
_SINGLE = ("theta_T_deg", "i_deg")
_BAND = ("theta_T_lower_deg", "theta_T_upper_deg")
_ARRAYS = ("t", "theta_D", "theta_E", "E_alpha", "E_beta", "D_alpha", "D_beta")


def csv_header(band: bool) -> tuple[str, ...]:
    """The CSV columns of a single-curve model, or of the free-rotating band."""
    return _COMMON + (_BAND if band else _SINGLE)


def read_only(a, dtype=None):
    """A read-only copy of ``a`` (as ``dtype``, else its own dtype kept; None stays None)."""
    if a is None:
        return None
    a = np.array(a, dtype=dtype)
    a.setflags(write=False)
    return a


def _frozen(a):
    if a is None:
        return None
    if isinstance(a, np.ma.MaskedArray):
        return np.ma.MaskedArray(read_only(a.filled(np.nan), float),
                                 mask=read_only(np.ma.getmaskarray(a)), copy=False)
    if a.dtype == float and not a.flags.writeable and a.base is None:
        return a  # already a read-only array of its own (shared between the sets of a batch)
    return read_only(a, float)


def _r(x: float) -> str:
    """Shortest text that reads back as the same double."""
    return repr(float(x))


@dataclass(frozen=True, eq=False)
class Result:
    """The solution of one model under one flow.

    Attributes
    ----------
    model, flow, method : str
        Registry names of what was solved and how (a Python flow object: ``python:<class>``).
    params : Mapping
        Every input: phi [deg], h [-], theta0 [deg], A [1/s], omega [rad/s],
        gamma_dot [1/s], rate [1/s], angle [deg], gamma_amplitude [-], shape, flow_file
        and its flow_file_sha256, t_end [s], n_points, dt [s], chi [deg] (None where not used).
    t : ndarray
        Sample times [s].
    theta_D, theta_E : ndarray
        Principal strain-rate and strain axes [deg], eq (7), continuous in t.
    E_alpha, E_beta, D_alpha, D_beta : ndarray
        Deviatoric strain [-] and strain rate [1/s], eq (6).
    theta_T, i : numpy.ma.MaskedArray or None
        Major principal stress axis and deviation i = theta_D - theta_T [deg];
        masked where the model has no real solution (``message`` says why);
        None for the free-rotating band.
    theta_T_lower, theta_T_upper : ndarray or None
        The free-rotating band (eq 23) [deg]; None for the other models.
    message : str
        What happened, including why samples are masked.
    stats : Stats
        The integrator's method, step or tolerances, and work.
    equations : str
        The paper's equations this result implements.
    euler_stability : float or None
        For ``method="euler"``: dt x max|df/dtheta_T| [-], where f = dtheta_T/dt is the
        model's right-hand side (the maximum over theta_T and t). Euler's method (32) is
        stable below 2 (:data:`rpam.EULER_STABILITY_LIMIT`); at or beyond it ``success`` is
        False and ``message`` says so. None for the other methods.
    D_v, eps_v : numpy.ma.MaskedArray or None
        With a dilatancy angle chi: the volumetric strain rate D11 + D22 [1/s] of eq (17a)
        and its integral eps_v [-] (extension, i.e. dilation, positive); None without chi.
    """

    model: str
    flow: str
    method: str
    params: Mapping[str, Any]
    t: np.ndarray
    theta_D: np.ndarray
    theta_E: np.ndarray
    E_alpha: np.ndarray
    E_beta: np.ndarray
    D_alpha: np.ndarray
    D_beta: np.ndarray
    theta_T: np.ma.MaskedArray | None
    i: np.ma.MaskedArray | None
    theta_T_lower: np.ndarray | None
    theta_T_upper: np.ndarray | None
    message: str
    stats: Any
    equations: str
    version: str = field(default="")
    euler_stability: float | None = None
    D_v: np.ma.MaskedArray | None = None
    eps_v: np.ma.MaskedArray | None = None

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray):
                object.__setattr__(self, f.name, _frozen(v))
        object.__setattr__(self, "params", MappingProxyType(dict(self.params)))

    # --- conveniences ----------------------------------------------------------------------
    @property
    def is_band(self) -> bool:
        return self.theta_T is None

    @property
    def valid(self) -> np.ndarray:
        """True where theta_T is a real solution (always True for the band)."""
        if self.theta_T is None:
            return np.ones(self.t.shape, dtype=bool)
        return ~np.ma.getmaskarray(self.theta_T)

    @property
    def euler_stable(self) -> bool:
        """False when an Euler run's step is at or beyond Euler's stability limit."""
        return self.euler_stability is None or self.euler_stability < EULER_STABILITY_LIMIT

    @property
    def success(self) -> bool:
        """True when every sample holds a real solution, by a stable step where Euler ran."""
        return bool(self.valid.all()) and self.euler_stable

    def command(self) -> str:
        """The ``rpam solve`` command line that regenerates this result (a table flow: from
        its file, whose SHA-256 the metadata records; a Python flow object has none)."""
        if self.flow.startswith("python:"):
            return f"none: the flow is a Python object ({self.flow[7:]}), not a name of rpam solve"
        parts = ["rpam", "solve", self.model, "--flow", self.flow]
        for name, (_, flag) in PARAM_COLUMNS.items():
            v = self.params.get(name)
            if v is None or name == "n_points" or flag is None:
                continue
            parts += [flag, str(v) if name in _TEXT else _r(v)]
        parts += ["--n-points", str(int(self.params["n_points"]))]
        if self.method != "explicit":
            parts += ["--method", self.method]
        return shlex.join(parts)

    def metadata(self) -> list[tuple[str, str]]:
        """The ``# key: value`` lines of the CSV, in order."""
        from .. import __version__

        st = self.stats
        meta = [("rpam", __version__), ("model", self.model), ("flow", self.flow)]
        for name, (key, _) in PARAM_COLUMNS.items():
            v = self.params.get(name)
            if name == "dt" or (v is None and name in _FLOW_ONLY):
                continue
            if name in _TEXT:
                meta.append((key, str(v)))
                continue
            meta.append((key, "" if v is None else (str(int(v)) if name == "n_points" else _r(v))))
        meta.append(("method", self.method))
        if self.method == "euler":
            meta.append(("dt_s", _r(st.dt)))
            if self.euler_stability is not None:
                meta.append(("euler_stability", _r(self.euler_stability)))
        elif st is not None and st.rtol is not None:
            meta.append(("rtol", _r(st.rtol)))
            meta.append(("atol_rad", _r(st.atol)))
        meta.append(("equations", self.equations))
        if st is not None:
            meta.append(("nfev", str(st.nfev)))
        meta.append(("message", self.message))
        meta.append(("command", self.command()))
        return meta

    def columns(self) -> dict[str, np.ndarray]:
        """The CSV columns by header name."""
        cols = {
            "t_s": self.t,
            "theta_D_deg": self.theta_D,
            "theta_E_deg": self.theta_E,
            "E_alpha": self.E_alpha,
            "E_beta": self.E_beta,
        }
        if self.is_band:
            cols["theta_T_lower_deg"] = self.theta_T_lower
            cols["theta_T_upper_deg"] = self.theta_T_upper
        else:
            cols["theta_T_deg"] = self.theta_T
            cols["i_deg"] = self.i
        if self.D_v is not None:
            cols["D_v_per_s"] = self.D_v
            cols["eps_v"] = self.eps_v
        return cols

    def to_pandas(self):
        """A pandas DataFrame with the CSV's columns (masked samples as NaN), the metadata in
        ``df.attrs`` (and the columns' units under ``attrs["units"]``). Needs pandas
        (``pip install "rpam[data]"``)."""
        from .interop import result_to_pandas

        return result_to_pandas(self)

    def _repr_html_(self):
        from .interop import result_html

        return result_html(self)

    def to_csv(self, path=None) -> str:
        """The CSV text (and, with ``path``, the file written through a temporary name)."""
        return csv_text(self.metadata(), self.columns(), path)


def csv_text(meta, cols, path=None):
    """rpam's CSV: ``# key: value`` lines of ``meta`` (pairs), then the columns ``cols`` (name
    -> array; masked samples as empty cells, floats as the shortest text that reads back
    exactly); with ``path``, also written there through a temporary name."""
    buf = io.StringIO()
    for k, v in meta:
        buf.write(f"# {k}: {v}\n")
    _write_rows(buf, cols)
    text = buf.getvalue()
    if path is not None:
        write_text_atomic(path, text)
    return text


def _write_rows(buf, cols, lead=None):
    names = list(cols)
    if lead is not None:
        names = [lead[0]] + names
    buf.write(",".join(names) + "\n")
    lists = []
    for v in cols.values():
        if isinstance(v, np.ma.MaskedArray):
            data = v.filled(np.nan).tolist()
            mask = np.ma.getmaskarray(v).tolist()
            lists.append(["" if m else repr(x) for x, m in zip(data, mask)])
        else:
            lists.append([repr(x) for x in np.asarray(v, dtype=float).tolist()])
    if lead is not None:
        lists.insert(0, [lead[1]] * len(lists[0]))
    buf.write("\n".join(",".join(row) for row in zip(*lists)))
    buf.write("\n")


def write_atomic(path, write, *, binary=False, suffix=""):
    """Call ``write(fh)`` on a temporary file beside ``path`` (named ``.NAME.PID.tmp`` +
    ``suffix``), fsync, then rename it onto ``path``. On any failure the temporary goes and
    nothing is left under ``path``; an OSError names ``path``, not the temporary. Returns
    ``path``."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    tmp = os.path.join(folder, f".{os.path.basename(path)}.{os.getpid()}.tmp{suffix}")
    try:
        with (open(tmp, "wb") if binary else open(tmp, "w", encoding="utf-8", newline="\n")) as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError) and not isinstance(exc, BrokenPipeError):
            # name the file the user asked for, not our temporary one
            raise OSError(exc.errno, exc.strerror or str(exc), path) from exc
        raise
    return path


def write_text_atomic(path, text):
    """Write ``text`` to ``path`` through a temporary file in the same folder, then rename."""
    write_atomic(path, lambda fh: fh.write(text))


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Many solutions of one model (one per parameter set), with the fields of
    :class:`Result` stacked along the first axis (``theta_T[k]`` is set ``k``).

    ``params`` maps each parameter to an array of one value per set.
    ``results`` holds the single :class:`Result` of each set; ``batch[k]`` is one.
    """

    results: tuple

    def __len__(self):
        return len(self.results)

    def __getitem__(self, k):
        return self.results[k]

    def __iter__(self):
        return iter(self.results)

    @property
    def model(self):
        return self.results[0].model

    @property
    def params(self):
        keys = self.results[0].params.keys()
        return MappingProxyType(
            {k: np.array([r.params[k] for r in self.results], dtype=object) for k in keys}
        )

    def __getattr__(self, name):
        if name in ("theta_T", "i"):
            if self.results[0].theta_T is None:
                return None
            return np.ma.stack([getattr(r, name) for r in self.results])
        if name in _ARRAYS or name in ("theta_T_lower", "theta_T_upper"):
            first = getattr(self.results[0], name)
            if first is None:
                return None
            return np.stack([getattr(r, name) for r in self.results])
        raise AttributeError(name)

    def to_xarray(self, vary=None):
        """An xarray Dataset: one variable per CSV column (units as attributes) over the
        dimensions (the varied parameter, ``t_s``), or (``set``, ``t_s``) with each varied
        parameter as a coordinate when several vary; the fixed parameters in ``attrs``.
        Needs xarray (``pip install "rpam[data]"``)."""
        from .interop import batch_to_xarray

        return batch_to_xarray(self, vary)

    def _repr_html_(self):
        from .interop import batch_html

        return batch_html(self)

    def varied(self) -> list[str]:
        """The parameters whose value differs between sets."""
        out = []
        for name in PARAM_COLUMNS:
            vals = [r.params.get(name) for r in self.results]
            if any(v != vals[0] for v in vals):
                out.append(name)
        return out

    def to_csv(self, path=None, vary: str | None = None) -> str:
        """All curves in one CSV; the leading column holds the varied parameter.

        ``vary`` names it (default: the one parameter that differs between sets).
        The metadata lines hold every fixed parameter, and one ``command`` line per
        curve regenerates it with ``rpam solve``.
        """
        varied = self.varied()
        if vary is None:
            if len(varied) > 1:
                raise ValueError(f"more than one parameter varies ({', '.join(varied)}): pass vary=")
            vary = varied[0] if varied else "theta0"
        if vary not in PARAM_COLUMNS:
            raise ValueError(f"vary must be one of {', '.join(PARAM_COLUMNS)}")
        lead_key = PARAM_COLUMNS[vary][0]
        buf = io.StringIO()
        first = self.results[0]
        for k, v in first.metadata():
            if k in ("command", "message", "nfev", "euler_stability") or k == lead_key:
                continue
            buf.write(f"# {k}: {v}\n")
        buf.write(f"# varied: {lead_key}\n")
        for r in self.results:
            buf.write(f"# curve: {lead_key}={_r(r.params[vary])}; message: {r.message}\n")
            buf.write(f"# command: {r.command()}\n")
        for idx, r in enumerate(self.results):
            part = io.StringIO()
            _write_rows(part, r.columns(), lead=(lead_key, _r(r.params[vary])))
            text = part.getvalue()
            buf.write(text if idx == 0 else text.split("\n", 1)[1])
        text = buf.getvalue()
        if path is not None:
            write_text_atomic(path, text)
        return text


def _parse_value(key, text):
    if text == "":
        return None
    if key == "n_points":
        return int(text)
    if key in _TEXT:
        return text
    return float(text)


def read_csv(source):
    """Read a CSV written by rpam back into arrays.

    Parameters
    ----------
    source : str or path-like
        A file name, or the CSV text itself (anything containing a newline).

    Returns
    -------
    meta : dict
        The ``# key: value`` lines (``command`` lines gathered in a list under ``commands``),
        parameters converted to numbers.
    columns : dict of str -> ndarray or numpy.ma.MaskedArray
        One array per column, by header name; empty fields are masked.
    """
    if isinstance(source, str) and "\n" in source:
        text = source
    else:
        with open(source, encoding="utf-8") as fh:
            text = fh.read()
    meta: dict[str, Any] = {"commands": []}
    lines = text.splitlines()
    k = 0
    while k < len(lines) and lines[k].startswith("#"):
        key, _, value = lines[k][1:].strip().partition(": ")
        key = key.rstrip(":")
        if key == "command":
            meta["commands"].append(value)
        elif key in _KEY_TO_PARAM:
            meta[key] = _parse_value(_KEY_TO_PARAM[key], value)
        else:
            meta.setdefault(key, value)
        k += 1
    names = lines[k].split(",")
    rows = [ln.split(",") for ln in lines[k + 1 :] if ln]
    columns = {}
    for j, name in enumerate(names):
        raw = [row[j] for row in rows]
        mask = np.array([s == "" for s in raw], dtype=bool)
        data = np.array([float(s) if s else np.nan for s in raw])
        columns[name] = np.ma.MaskedArray(data, mask=mask) if mask.any() else data
    return meta, columns


def with_message(result: Result, message: str) -> Result:
    """A copy of ``result`` with another message."""
    return replace(result, message=message)
