"""Static figures (matplotlib, Agg: no display needed) of results, Table 1 and the calibration.

Each function takes results and returns a :class:`matplotlib.figure.Figure` built without
pyplot (no global state); :func:`save_png` writes one atomically (``write_atomic``).
Angles in degrees, times in seconds.  matplotlib is the ``plot`` extra: ``pip install rpam[plot]``.
"""

from __future__ import annotations

import numpy as np

from .._solving.result import write_atomic

__all__ = [
    "plot_theta_T",
    "plot_strain_path",
    "plot_table1",
    "plot_calibration",
    "save_png",
]

_SIZE = (6.4, 4.6)


def _wrap(title, width=80):
    import textwrap

    return "\n".join(textwrap.wrap(title, width))


def _figure(size=_SIZE, ncols=1, nrows=1, **subplots):
    """A Figure (no pyplot) and its axes, ``fig.subplots(nrows, ncols, **subplots)``."""
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError("rpam's figures need matplotlib: pip install 'rpam[plot]'") from exc
    fig = Figure(figsize=size, layout="constrained")
    axes = fig.subplots(nrows, ncols, **subplots)
    return fig, axes


def _label(name, value):
    units = {"phi": ("φ", "°"), "theta0": ("θ_T⁰", "°"), "h": ("h", "")}
    sym, unit = units.get(name, (name, ""))
    return f"{sym} = {value:g}{unit}"


def plot_theta_T(curves, *, vary=None, coaxial=True, band=None, title=None, xaxis="theta_D"):
    """theta_T against the rotation of the strain-rate axes, with the coaxial line and band.

    Parameters
    ----------
    curves : Result, BatchResult or sequence of Result
        Single-curve solutions (one line each); may be empty when only a band is drawn.
    vary : str, optional
        The parameter that labels each curve (``phi``, ``theta0``, ``h``).
    coaxial : bool
        Draw the coaxial model, theta_T = theta_D (dashed).
    band : Result, optional
        A free-rotating solution: its admissible band theta_D -/+ phi/2 is shaded.
    title : str, optional
    xaxis : {"theta_D", "t"}
        Abscissa: theta_D [deg] decreasing to the right (the axes turn clockwise), or t [s].

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _figure()
    curves = [curves] if hasattr(curves, "theta_T") and not hasattr(curves, "results") else list(curves)
    ref = curves[0] if curves else band
    x_of = (lambda r: r.theta_D) if xaxis == "theta_D" else (lambda r: r.t)
    if band is not None:
        ax.fill_between(x_of(band), band.theta_T_lower, band.theta_T_upper, color="tab:orange",
                        alpha=0.3, lw=0, label=f"free-rotating band, θ_D ∓ φ/2 (φ = {band.params['phi']:g}°)")
        ax.plot(x_of(band), band.theta_T_lower, color="tab:orange", lw=0.8)
        ax.plot(x_of(band), band.theta_T_upper, color="tab:orange", lw=0.8)
    colours = _colours(len(curves))
    for r, c in zip(curves, colours):
        lab = _label(vary, r.params[vary]) if vary else r.model
        ax.plot(x_of(r), r.theta_T, color=c, lw=1.3, label=lab)
    if coaxial and ref is not None:
        ax.plot(x_of(ref), ref.theta_D, "k--", lw=1.0, label="coaxial, θ_T = θ_D")
    if xaxis == "theta_D":
        ax.set_xlim(float(ref.theta_D[0]), float(ref.theta_D[-1]))  # decreasing: time runs right
        ax.set_xlabel("principal strain-rate angle θ_D [°]  (decreasing: axes turn clockwise)")
        span = float(ref.theta_D[0] - ref.theta_D[-1])
        step = 45 if span <= 400 else 90
        ticks = np.arange(np.floor(ref.theta_D[-1] / step) * step, ref.theta_D[0] + 1e-9, step)
        ax.set_xticks(ticks)
    else:
        ax.set_xlabel("time t [s]")
    ax.set_ylabel("principal stress angle θ_T [°]")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(fontsize=7, loc="best", ncols=2 if len(curves) > 5 else 1)
    if title:
        ax.set_title(_wrap(title), fontsize=8)
    return fig


def _colours(n):
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    return [cmap(x) for x in np.linspace(0.0, 0.9, max(n, 1))][:n]


def plot_strain_path(result, *, title=None):
    """Fig 1: the strain path on the E_alpha-E_beta plane (a circle, clockwise) and the axes' angles.

    Parameters
    ----------
    result : Result
        Any solution under the RPAM flow (its E_alpha, E_beta, theta_E, theta_D are drawn).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, (ax, bx) = _figure(size=(9.0, 4.2), ncols=2)
    Ea, Eb = np.asarray(result.E_alpha), np.asarray(result.E_beta)
    ax.plot(Ea, Eb, color="tab:blue", lw=1.5, label="strain path, eq (13)")
    n = Ea.size
    lap = int(np.searchsorted(np.asarray(result.t), np.pi / abs(result.params['omega']))) or n  # one lap
    for k in (lap // 8, 3 * lap // 8, 5 * lap // 8, 7 * lap // 8):  # direction of travel
        ax.annotate("", xy=(Ea[k + 1], Eb[k + 1]), xytext=(Ea[k - 1], Eb[k - 1]),
                    arrowprops=dict(arrowstyle="-|>", color="tab:blue", lw=1.2))
    k = n // 12  # one state, with its 2 theta_E direction from the origin
    ax.plot([0, Ea[k]], [0, Eb[k]], color="tab:red", lw=1.0)
    ax.plot(Ea[k], Eb[k], "o", color="tab:red", ms=4,
            label=f"E at t = {result.t[k]:.2g} s: 2θ_E = {2 * float(result.theta_E[k]):.1f}°")
    ax.axhline(0, color="0.5", lw=0.5)
    ax.axvline(0, color="0.5", lw=0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("E_α = E11 − E22 [−]")
    ax.set_ylabel("E_β = 2 E12 [−]")
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(True, lw=0.4, alpha=0.5)
    bx.plot(result.t, result.theta_D, color="k", lw=1.2, label="θ_D = 45° − ωt (eq 14)")
    bx.plot(result.t, result.theta_E, color="tab:red", lw=1.2, label="θ_E = 45° − ωt/2 (eq 14)")
    bx.set_xlabel("time t [s]")
    bx.set_ylabel("principal axis angle [°]")
    bx.legend(fontsize=7)
    bx.grid(True, lw=0.4, alpha=0.5)
    if title:
        fig.suptitle(_wrap(title, 110), fontsize=8)
    return fig


def plot_table1(table, *, title=None):
    """Table 1 as a convergence plot: |theta_T(3 s; dt) - theta_T(3 s; 2e-7)| against dt.

    Parameters
    ----------
    table : dict
        As returned by ``rpam._teaching.reproduce.table1()``: arrays ``dt``, ``theta_T``, ``paper_theta_T``.
    """
    fig, ax = _figure(size=(6.0, 4.2))
    dt = np.asarray(table["dt"])
    ref = float(table["theta_T"][-1])
    ours = np.abs(np.asarray(table["theta_T"])[:-1] - ref)
    paper = np.abs(np.asarray(table["paper_theta_T"])[:-1] - float(table["paper_theta_T"][-1]))
    ax.loglog(dt[:-1], ours, "o-", color="tab:blue", label="rpam (Euler, eq 32), A = 0.02π")
    ax.loglog(dt[:-1], paper, "x", color="tab:red", ms=9, label="paper, Table 1 (printed digits)")
    ax.loglog(dt[:-1], ours[0] * dt[:-1] / dt[0], ":", color="0.4", label="first order, ∝ Δt")
    ax.set_xlabel("Euler step Δt [s]")
    ax.set_ylabel("|θ_T(3 s; Δt) − θ_T(3 s; 2·10⁻⁷ s)| [°]")
    ax.grid(True, which="both", lw=0.4, alpha=0.5)
    ax.legend(fontsize=7)
    if title:
        ax.set_title(_wrap(title), fontsize=8)
    return fig


def plot_calibration(grid, *, title=None):
    """Fig 6: calibrated h against phi for each target averaged i, the +/- tol interval shaded.

    Parameters
    ----------
    grid : CalibrationGrid
    """
    fig, ax = _figure()
    colours = _colours(grid.i_target.size)
    for j, c in enumerate(colours):
        ok = np.isfinite(grid.h[:, j])
        hi = np.where(np.isfinite(grid.h_high[:, j]), grid.h_high[:, j], np.nan)
        ax.fill_between(grid.phi[ok], grid.h_low[ok, j], hi[ok], color=c, alpha=0.25, lw=0)
        ax.plot(grid.phi[ok], grid.h[ok, j], "o-", ms=2.5, lw=1.2, color=c,
                label=f"i = {grid.i_target[j]:g}° (±{grid.tol:g}°)")
    ok = np.isfinite(grid.h_lock)
    if ok.any():
        ax.plot(grid.phi[ok], grid.h_lock[ok], "k--", lw=1.0,
                label="lock threshold over the window (below: slipping)")
    ax.set_yscale("log")
    ax.set_xlabel("angle of internal friction φ [°]")
    ax.set_ylabel("revised double-shearing parameter h [−]")
    ax.grid(True, which="both", lw=0.4, alpha=0.5)
    ax.legend(fontsize=7, ncols=2)
    if title:
        ax.set_title(_wrap(title), fontsize=8)
    return fig


def save_png(fig, path, dpi=100):
    """Write ``fig`` as PNG to ``path`` through :func:`rpam._solving.result.write_atomic` (a
    temporary file in the same folder, fsynced, then renamed; an error names ``path``)."""
    return write_atomic(path, lambda fh: fig.savefig(fh, dpi=dpi, format="png"), binary=True, suffix=".png")
