"""Regenerate the paper's Table 1 and Figs 1-6 (section 4) from the presets, as CSV and PNG.

Every item's settings come from ``presets.toml`` (the same data the explorer reads); the
rate models are integrated with the paper's Euler method (eq 32) at its step, 2e-5 s.
REPRODUCTION.md sets each item against the paper's text.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from .._analysis.measures import classify
from .._solving.presets import get_preset
from .._solving.solve import solve, solve_batch

__all__ = ["reproduce"]

#: The paper's Euler step (section 4) [s].
PAPER_DT = 2.0e-5


def _method(model):
    from .._solving.models import get_model

    return ("euler", PAPER_DT) if get_model(model).integrated else ("adaptive", None)


# --- Table 1 ------------------------------------------------------------------------------
def table1():
    """Table 1: theta_T at t = 3 s by Euler's method for six steps (double-shearing, phi = 35 deg).

    Returns
    -------
    dict
        ``dt`` [s], ``theta_T`` [deg], ``relative_error_percent`` (against the smallest step),
        the paper's ``paper_theta_T`` and ``paper_relative_error_percent``, ``commands``, the
        preset's settings, and ``theta_T_A004`` [deg]: theta_T(3 s) at dt = 2e-5 with the
        A = 0.04 pi that section 4 states (it does not give the printed digits).
    """
    p = get_preset("table1")
    dts = [float(d) for d in p["dt"]]
    values, commands = [], []
    for dt in dts:
        r = solve(p["models"][0], phi=p["phi"], theta0=p["theta0"], A=p["A"], omega=p["omega"],
                  t_end=p["t_end"], method="euler", dt=dt, n_points=2)
        values.append(float(r.theta_T[-1]))
        commands.append(r.command())
    values = np.array(values)
    rel = np.abs(values - values[-1]) / values[-1] * 100.0
    other = solve(p["models"][0], phi=p["phi"], theta0=p["theta0"], A=0.04 * math.pi,
                  omega=p["omega"], t_end=p["t_end"], method="euler", dt=PAPER_DT, n_points=2)
    return {
        "dt": np.array(dts),
        "theta_T": values,
        "relative_error_percent": rel,
        "paper_theta_T": np.array(p["paper_theta_T"], float),
        "paper_relative_error_percent": np.array(list(p["paper_relative_error_percent"]) + [np.nan]),
        "commands": commands,
        "preset": dict(p),
        "theta_T_A004": float(other.theta_T[-1]),
    }


def format_table1(table):
    """Table 1 as aligned text: our digits next to the paper's."""
    head = (f"{'dt [s]':>8}  {'theta_T(3 s) [deg]':>18}  {'paper [deg]':>11}  "
            f"{'diff [1e-6 deg]':>15}  {'rel. error [%]':>14}  {'paper [%]':>9}")
    lines = [
        "Table 1: double-shearing, phi = 35 deg, theta_T0 = 45 deg, Euler (eq 32), "
        "A = 0.02 pi 1/s, omega = 0.1 pi rad/s",
        head,
        "-" * len(head),
    ]
    for k, dt in enumerate(table["dt"]):
        ours, paper = table["theta_T"][k], table["paper_theta_T"][k]
        last = k == len(table["dt"]) - 1
        rel = "(reference)" if last else f"{table['relative_error_percent'][k]:.6g}"
        prel = "" if last else f"{table['paper_relative_error_percent'][k]:.6g}"
        lines.append(f"{dt:8.1e}  {ours:18.7f}  {paper:11.6f}  {(ours - paper) * 1e6:15.2f}  "
                     f"{rel:>14}  {prel:>9}")
    lines.append(f"(with section 4's A = 0.04 pi instead: theta_T(3 s) = {table['theta_T_A004']:.6f} deg "
                 "at dt = 2e-5 s, not the printed 52.13)")
    return "\n".join(lines)


def _table1_csv(table):
    from .. import __version__

    p = table["preset"]
    out = [
        f"# rpam: {__version__}",
        "# item: table1 (Jiang & Harris, Table 1, section 4.1)",
        f"# model: {p['models'][0]}",
        f"# phi_deg: {p['phi']!r}",
        f"# theta0_deg: {p['theta0']!r}",
        f"# A_per_s: {p['A']!r}  (0.02 pi: the value that reproduces the printed digits; section 4 states 0.04 pi)",
        f"# omega_rad_per_s: {p['omega']!r}",
        f"# t_end_s: {p['t_end']!r}",
        "# method: euler (eq 32)",
        f"# theta_T_at_A_0.04pi_dt_2e-5_deg: {table['theta_T_A004']!r}",
    ]
    out += [f"# command: {c}" for c in table["commands"]]
    out.append("dt_s,theta_T_deg,paper_theta_T_deg,diff_deg,relative_error_percent,paper_relative_error_percent")
    for k, dt in enumerate(table["dt"]):
        pr = table["paper_relative_error_percent"][k]
        out.append(",".join([
            repr(float(dt)), repr(float(table["theta_T"][k])), repr(float(table["paper_theta_T"][k])),
            repr(float(table["theta_T"][k] - table["paper_theta_T"][k])),
            repr(float(table["relative_error_percent"][k])), "" if np.isnan(pr) else repr(float(pr)),
        ]))
    return "\n".join(out) + "\n"


# --- figures --------------------------------------------------------------------------------
def family(name):
    """The curves of a preset with a varied parameter: (BatchResult, vary)."""
    p = get_preset(name)
    model = p["models"][0]
    method, dt = _method(model)
    kw = {k: p[k] for k in ("phi", "h", "theta0") if k in p}
    vary = p.get("family")
    if vary:
        kw[vary] = list(p["values"])
    return solve_batch(model, A=p["A"], omega=p["omega"], t_end=p["t_end"], method=method,
                       dt=dt, **kw), vary


def responses(batch, vary):
    """The classifier's verdict per curve (rows of dicts)."""
    rows = []
    for r in batch:
        c = classify(r)
        rows.append({
            vary or "curve": r.params[vary] if vary else 0, "state": c.state,
            "mean_i_deg": c.mean_i, "spread_i_deg": c.spread_i,
            "drift_deg_per_turn": c.drift_deg_per_turn,
            "max_period_change_deg": c.max_period_change,
            "last_period_change_deg": c.last_period_change, "slips": c.slips,
        })
    return rows


def _rows_csv(rows, head):
    from .. import __version__

    keys = list(rows[0])
    lines = [f"# rpam: {__version__}"] + [f"# {h}" for h in head] + [",".join(keys)]
    for row in rows:
        lines.append(",".join(v if isinstance(v, str) else repr(float(v)) for v in row.values()))
    return "\n".join(lines) + "\n"


def _write(path, text):
    from .._solving.result import write_text_atomic

    write_text_atomic(path, text)
    return path


def _title(p):
    return f"{p['title']} (§{p['section']}): {p['caption']}"


def _item_table1(out, dpi):
    from .._plotting.figures import plot_table1, save_png

    t = table1()
    p = t["preset"]
    files = [_write(out / "table1.csv", _table1_csv(t)),
             save_png(plot_table1(t, title=_title(p)), out / "table1.png", dpi)]
    return {"files": files, "table": t}


def _item_fig1(out, dpi):
    from .._plotting.figures import plot_strain_path, save_png

    p = get_preset("fig1")
    r = solve("coaxial", A=p["A"], omega=p["omega"], t_end=p["t_end"])
    files = [_write(out / "fig1.csv", r.to_csv()),
             save_png(plot_strain_path(r, title=_title(p)), out / "fig1.png", dpi)]
    return {"files": files, "result": r}


def _item_family(name):
    def run(out, dpi):
        from .._plotting.figures import plot_theta_T, save_png

        p = get_preset(name)
        batch, vary = family(name)
        rows = responses(batch, vary)
        files = [
            _write(out / f"{name}.csv", batch.to_csv(vary=vary)),
            _write(out / f"{name}_response.csv", _rows_csv(rows, [
                f"item: {name}", f"model: {batch.model}",
                "classifier: rpam.classify(result, transient_deg=120)"])),
            save_png(plot_theta_T(list(batch), vary=vary, title=_title(p)), out / f"{name}.png", dpi),
        ]
        return {"files": files, "batch": batch, "responses": rows}

    return run


def _item_fig3(out, dpi):
    from .._plotting.figures import plot_theta_T, save_png

    p = get_preset("fig3")
    band = solve("free-rotating", phi=p["phi"], A=p["A"], omega=p["omega"], t_end=p["t_end"])
    files = [_write(out / "fig3.csv", band.to_csv()),
             save_png(plot_theta_T([], band=band, title=_title(p)), out / "fig3.png", dpi)]
    return {"files": files, "result": band}


def fig6_grid():
    """Fig 6's calibration grid from its preset (CalibrationGrid)."""
    from .._analysis.calibrate import calibrate_grid

    p = get_preset("fig6")
    start, stop, step = (float(x) for x in p["phi"])
    phis = np.round(np.arange(start, stop + step / 2, step), 10)
    return calibrate_grid(phis, list(p["i_targets"]), p["tol_deg"], theta0=p["theta0"],
                          A=p["A"], omega=p["omega"], window=tuple(p["window_deg"]))


def _item_fig6(out, dpi):
    from .._plotting.figures import plot_calibration, save_png

    p = get_preset("fig6")
    g = fig6_grid()
    files = [_write(out / "fig6.csv", g.to_csv()),
             save_png(plot_calibration(g, title=_title(p)), out / "fig6.png", dpi)]
    return {"files": files, "grid": g}


#: Item name -> function(out_dir: Path, dpi) -> dict with "files" and the computed objects.
ITEMS = {
    "table1": _item_table1,
    "fig1": _item_fig1,
    "fig2a": _item_family("fig2a"),
    "fig2b": _item_family("fig2b"),
    "fig3": _item_fig3,
    "fig4a": _item_family("fig4a"),
    "fig4b": _item_family("fig4b"),
    "fig5": _item_family("fig5"),
    "fig6": _item_fig6,
}


def reproduce(item, out, *, dpi=100):
    """Write one item's CSV and PNG files into folder ``out`` (created if missing).

    Parameters
    ----------
    item : str
        One of :data:`ITEMS` (``table1``, ``fig1``, ``fig2a``, ``fig2b``, ``fig3``, ``fig4a``,
        ``fig4b``, ``fig5``, ``fig6``).
    out : str or path-like
        Output folder.
    dpi : int
        PNG resolution [dots per inch], default 100.

    Returns
    -------
    dict
        ``files``: the paths written; plus the computed objects (``table``, ``batch``,
        ``responses``, ``grid``, ``result``) for the item.
    """
    from .._solving.validate import ParameterError

    if item not in ITEMS:
        raise ParameterError("item", item, "one of " + ", ".join(ITEMS))
    if isinstance(dpi, bool) or not isinstance(dpi, int) or not 20 <= dpi <= 600:
        raise ParameterError("dpi", dpi, "a whole number, 20 <= dpi <= 600")
    out = Path(os.fspath(out))
    out.mkdir(parents=True, exist_ok=True)
    res = ITEMS[item](out, dpi)
    res["files"] = [Path(f) for f in res["files"]]
    return res
