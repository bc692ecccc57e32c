"""Static figure (matplotlib, Agg: no display) of the lock map.

Built without pyplot (no global state), in the style of ``rpam._plotting.figures``.
matplotlib is the ``plot`` extra: ``pip install rpam[plot]``.
"""

from __future__ import annotations

import numpy as np

from .figures import _figure

__all__ = ["plot_lock_map"]


def plot_lock_map(lmap, *, points=(), title=None, size=(7.0, 4.8)):
    """The (a, b) plane coloured by rho, mean-i contours where locked, the boundary +-a_c(b).

    Parameters
    ----------
    lmap : LockMap
        From :func:`rpam.lock_map`.
    points : sequence of LockPoint
        Markers (from :func:`rpam.where`), labelled by model.
    title : str, optional
    size : (float, float)
        Figure size [in].

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _figure(size)
    a, b = lmap.a, lmap.b
    mesh = ax.pcolormesh(a, b, lmap.rho, shading="nearest", cmap="viridis",
                         vmin=0.0, vmax=max(1.0, float(np.nanmax(lmap.rho))))
    fig.colorbar(mesh, ax=ax, label="rotation number ρ (0: locked)")
    mi = lmap.mean_i_locked
    if np.isfinite(mi).sum() > 4:
        # contours on each side (revised a > 0, double-shearing a < 0) separately
        for side in (a > 0, a < 0):
            if side.sum() < 2:
                continue
            z = mi[:, side]
            if np.isfinite(z).sum() < 4:
                continue
            cs = ax.contour(a[side], b, z, levels=8, colors="white", linewidths=0.7)
            ax.clabel(cs, fontsize=6, fmt="%.0f°")
    for sgn in (1.0, -1.0):
        ac = sgn * lmap.a_c
        inside = (ac >= a[0]) & (ac <= a[-1])
        ax.plot(np.where(inside, ac, np.nan), b, color="tab:red", lw=1.4,
                label="lock boundary ±a_c(b)" if sgn > 0 else None)
    markers = {"revised-double-shearing": ("o", "revised"), "double-shearing": ("s", "double-shearing")}
    for p in points:
        m, name = markers.get(p.model, ("^", p.model))
        ax.plot([p.a], [p.b], m, ms=7, mfc="white", mec="black",
                label=f"{name}: ρ = {p.rho:.3g}, {p.state}")
    ax.set_xlim(a[0], a[-1])
    ax.set_ylim(b[0], b[-1])
    ax.set_xlabel("a [−]  (revised: b h / sin φ;  double-shearing: −b / sin φ)")
    ax.set_ylabel("b = A / ω [−]")
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(title or f"du/dτ = 1 + a cos u − b cos τ; white: mean i [°] over "
                 f"{lmap.window[0]:g}–{lmap.window[1]:g}° of rotation, θ_T⁰ = {lmap.theta0:g}°",
                 fontsize=8)
    return fig
