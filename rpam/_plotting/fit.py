"""Figure (matplotlib, Agg: no display) of a fit: the data and the fitted model(s) against t,
and the residuals.

Built without pyplot (no global state), in the style of ``rpam._plotting.figures``.
matplotlib is the ``plot`` extra: ``pip install rpam[plot]``.
"""

from __future__ import annotations

from .._fitting.fit import Comparison
from .figures import _figure

__all__ = ["plot_fit"]


def plot_fit(fit_or_comparison, *, title=None):
    """A figure of the data and the fitted model(s) against t, and the residuals.

    Parameters
    ----------
    fit_or_comparison : FitResult or Comparison
        One fit, or every fit of a comparison.
    title : str, optional
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
        Needs matplotlib (``pip install "rpam[plot]"``).
    """
    fits = list(fit_or_comparison.fits) if isinstance(fit_or_comparison, Comparison) else [fit_or_comparison]
    d = fits[0].data
    fig, (ax, axr) = _figure((7.0, 6.0), nrows=2, sharex=True, height_ratios=[3, 1])
    sym = "θ_T" if d.kind == "theta_T" else "i"
    if d.sigma is not None:
        ax.errorbar(d.t, d.values, yerr=d.sigma, fmt=".", ms=3, lw=0.5, color="0.3", label="data")
    else:
        ax.plot(d.t, d.values, ".", ms=3, color="0.3", label="data")
    for f in fits:
        est = ", ".join(f.estimate_text(n) for n in f.free)
        # the fit shifted by whole half-turns onto the data (the residual is modulo 180 deg)
        shown = d.values - f.residuals
        line, = ax.plot(d.t, shown, lw=1.2, label=f"{f.model}" + (f" ({est})" if est else ""))
        axr.plot(d.t, f.residuals, ".", ms=2, color=line.get_color())
    ax.set_ylabel(f"{sym} [deg]")
    ax.legend(fontsize=8)
    axr.axhline(0.0, color="0.5", lw=0.8)
    axr.set_xlabel("t [s]")
    axr.set_ylabel("residual [deg] (mod 180)")
    ax.set_title(title or f"{d.source}: {d.n} points")
    return fig
