"""``rpam animate``: the soil element, its two Mohr circles and theta_T(theta_D), frame by frame.

Every number drawn comes from rpam (:func:`rpam.solve`, :func:`rpam._analysis.element.element_frames`,
:func:`rpam._analysis.element.stress_state`, :func:`rpam._analysis.element.coulomb_points`, ...); this module
only places them. Angles are degrees at the public boundary, times seconds.

A frame has three panels:

- **the element**: the unit square carried by F(t), the velocity arrows v = L x, the
  strain-rate cross at theta_D (black, the major stretching thick), each model's stress
  cross at theta_T (in the model's colour, sigma_3 along theta_T thick) with its slip lines
  S1, S2 (dashed), and for the free-rotating band the wedge theta_D -/+ phi/2;
- **the Mohr circles**: the stress circle (compression positive, over p) with the Coulomb
  lines tau = +/- sigma tan phi, the pole P and the X-face point; the strain-rate circle
  (extension positive) [1/s] with its pole and X-face point;
- **theta_T against theta_D** over the whole solution (against t when theta_D does not turn,
  as in simple shear), with the frame's place marked.

matplotlib (Agg, no display, no pyplot state) and Pillow are imported only when a frame is
drawn, so ``import rpam`` does not import them. GIFs are written by Pillow, frame by frame
on one palette (no ffmpeg, one frame in memory); every file is written to a temporary name
in the same folder and renamed, so a failure leaves nothing under the name asked for.
"""

from __future__ import annotations

import math
import numbers
import os
import re
from collections.abc import Mapping

import numpy as np

from .._analysis.element import axis_segments, coulomb_points, element_frames, mohr_circle, stress_state
from .._solving.result import Result, write_atomic
from .._solving.solve import DEFAULTS, solve
from .._solving.validate import ParameterError, real_scalar

__all__ = ["animate", "render_frame"]

DEFAULT_FPS = 20
DEFAULT_FRAMES = 120
DEFAULT_SIZE = (1200, 600)
FPS_RANGE = (1, 60)
FRAMES_RANGE = (2, 600)
SIZE_RANGE = (200, 2400)
#: Largest frame, width x height [px] (2400 x 1600).
MAX_PIXELS = 2400 * 1600
SUFFIXES = (".gif", ".png")
_DPI = 100
_EXTENT = 1.5  # the velocity arrows' lattice spans [-_EXTENT, _EXTENT]^2 (element_frames' default)
_COLOURS = ("tab:red", "tab:blue", "tab:green", "tab:purple", "tab:brown", "tab:cyan")
_BAND_COLOUR = "tab:orange"
_SCENE_SAMPLES = 2001  # at most this many samples fix the element view's limits


# --- validation --------------------------------------------------------------------------
def _check_fps(fps):
    allowed = f"{FPS_RANGE[0]} <= fps <= {FPS_RANGE[1]} [1/s]"
    try:
        v = real_scalar("fps", fps)
    except ParameterError:
        raise ParameterError("fps", fps, allowed) from None
    if not FPS_RANGE[0] <= v <= FPS_RANGE[1]:
        raise ParameterError("fps", fps, allowed)
    return v


def _check_frames(frames):
    allowed = f"a whole number, {FRAMES_RANGE[0]} <= frames <= {FRAMES_RANGE[1]}"
    if isinstance(frames, bool | np.bool_) or not isinstance(frames, numbers.Real):
        raise ParameterError("frames", frames, allowed)
    v = real_scalar("frames", frames)
    if v != int(v) or not FRAMES_RANGE[0] <= v <= FRAMES_RANGE[1]:
        raise ParameterError("frames", frames, allowed)
    return int(v)


def _check_size(size):
    lo, hi = SIZE_RANGE
    allowed = (f"WxH [px], {lo} <= W <= {hi} and {lo} <= H <= {hi}, W*H <= {MAX_PIXELS} "
               f"(e.g. 2400x1600)")
    if isinstance(size, str):
        m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", size)
        if not m:
            raise ParameterError("size", size, allowed)
        w, h = int(m.group(1)), int(m.group(2))
    else:
        try:
            w, h = size
        except (TypeError, ValueError):
            raise ParameterError("size", size, allowed) from None
        if not all(isinstance(x, numbers.Integral) and not isinstance(x, bool | np.bool_) for x in (w, h)):
            raise ParameterError("size", size, allowed)
        w, h = int(w), int(h)
    if not (lo <= w <= hi and lo <= h <= hi and w * h <= MAX_PIXELS):
        raise ParameterError("size", size if isinstance(size, str) else f"{w}x{h}", allowed)
    return w, h


def _check_out(out, t):
    """The output's kind, "gif" or "png", from its suffix; --t only with .png."""
    path = os.fspath(out)
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in SUFFIXES:
        raise ParameterError("out", path, "a file name ending in .gif (the animation) or .png "
                             "(one frame, at --t)")
    if suffix == ".gif" and t is not None:
        raise ParameterError("t", t, "only with an --out ending in .png (one frame); a .gif "
                             "holds the whole solution")
    return suffix[1:]


def _check_t(t, results):
    first = next(iter(results.values()))
    t0, t1 = float(first.t[0]), float(first.t[-1])
    allowed = f"{t0:g} <= t <= {t1:g} [s] (the solution's span)"
    try:
        v = real_scalar("t", t)
    except ParameterError:
        raise ParameterError("t", t, allowed) from None
    if not t0 <= v <= t1:
        raise ParameterError("t", t, allowed)
    return v


def _results_of(source, solve_kwargs):
    """{model: Result} of a model name (solved here), a Result, or a mapping of results."""
    if isinstance(source, str):
        return {source: solve(source, **solve_kwargs)}
    if solve_kwargs:
        raise ParameterError(", ".join(sorted(solve_kwargs)), "given with results",
                             "solve settings only with a model name (the results are solved)")
    if isinstance(source, Result):
        return {source.model: source}
    if isinstance(source, Mapping) and source and all(isinstance(r, Result) for r in source.values()):
        results = dict(source)
        first = next(iter(results.values()))
        for r in results.values():
            same_flow = r.flow == first.flow and all(
                r.params.get(k) == first.params.get(k)
                for k in ("A", "omega", "gamma_dot", "rate", "angle", "gamma_amplitude", "shape",
                          "flow_file_sha256"))
            if not same_flow or not np.array_equal(r.t, first.t):
                raise ParameterError("results", "of different flows or times",
                                     "results of one flow on the same sample times")
        return results
    raise ParameterError("source", type(source).__name__,
                         "a model name, a Result, or a mapping {model: Result}")


def _phi_of(results):
    """The angle of friction the circles and slip lines are drawn for [deg]: the results'
    (the first that has one), else the paper's 35 deg (coaxial does not use phi)."""
    for r in results.values():
        if r.params.get("phi") is not None:
            return float(r.params["phi"]), False
    return float(DEFAULTS["phi"]), True


def frame_times(results, frames):
    """The times [s] of the animation's frames: ``frames`` evenly spaced over the solution.

    Parameters
    ----------
    results : Result or Mapping[str, Result]
    frames : int
        2 <= frames <= 600, and at most the solution's number of samples (each frame
        shows its own sample).

    Returns
    -------
    ndarray (frames,)
        Times [s] from the first to the last sample.
    """
    results = _results_of(results, {})
    n = _check_frames(frames)
    first = next(iter(results.values()))
    if n > first.t.size:
        raise ParameterError("frames", frames, f"{FRAMES_RANGE[0]} <= frames <= "
                             f"{min(FRAMES_RANGE[1], first.t.size)} (at most the solution's "
                             f"{first.t.size} samples: raise --n-points)")
    return np.linspace(float(first.t[0]), float(first.t[-1]), n)


# --- drawing -----------------------------------------------------------------------------
def _masked_nan(a):
    return np.ma.filled(np.ma.asarray(a, dtype=float), np.nan)


def _fmt_angle(x):
    return "—" if not np.isfinite(x) else f"{x:.1f}°"


def _extremes(a):
    """The smallest and largest finite values of ``a``; (nan,) when it has none."""
    a = _masked_nan(a)
    a = a[np.isfinite(a)]
    return (float(a.min()), float(a.max())) if a.size else (math.nan,)


def _fitted(width, size, room):
    """The font size [pt], at most ``size``, at which ``width(size)`` [px] fits in ``room``
    [px] (a width grows about as the font; a few steps settle the glyphs' rounding, and
    at the smallest sizes the fonts' whole pixels)."""
    for _ in range(12):
        got = width(size)
        if got <= room:
            break
        size *= min(0.995 * room / got, 0.97)
    return size


def _equal_limits(ax, size, x0, x1, y0, y1):
    """Limits holding [x0, x1] x [y0, y1] with one scale on both axes (a circle is round),
    widened about the centre to the axes' box; no aspect machinery, so nothing moves."""
    w, h = size
    box = ax.get_position()
    ratio = (box.width * w) / (box.height * h)  # box width over height [px/px]
    dx, dy = x1 - x0, y1 - y0
    if dx / dy < ratio:
        grow = 0.5 * (dy * ratio - dx)
        x0, x1 = x0 - grow, x1 + grow
    else:
        grow = 0.5 * (dx / ratio - dy)
        y0, y1 = y0 - grow, y1 + grow
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)


class _Scene:
    """One figure with every artist made once; :meth:`draw` moves them to frame k.

    The axes' limits depend on the results only (never on the frames asked for), so a frame
    at t is the same picture whether it is drawn alone or inside an animation.

    So does the layout (:meth:`_place`, once per scene): the texts are measured with the
    figure's renderer and the panels placed around them. The header's font shrinks to the
    figure's width, the legend's too; every panel's top (with its title) sits below the
    header's real height and its bottom (with its x-axis labels) above the legend's, never
    beyond the boxes of a one-line header (tops at 0.80 and 0.90 of the height, bottoms at
    0.17 and 0.135). The element's title is sized for the widest line any frame can show
    (each number at the extremes of the results): its font shrinks to the room between the
    element panel's left edge and the stress panel's y-axis labels, and below 3/4 of the
    figure's font each line is wrapped in two instead.
    """

    def __init__(self, results, size):
        try:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure
            from matplotlib.patches import Circle, Polygon, Wedge
        except ImportError as exc:  # pragma: no cover - depends on the install
            raise ImportError("rpam animate needs matplotlib: pip install 'rpam[plot]'") from exc
        self.results = results
        self.models = [m for m, r in results.items() if not r.is_band]
        self.band = next((r for r in results.values() if r.is_band), None)
        self.first = first = next(iter(results.values()))
        self.phi, self.phi_default = _phi_of(results)
        w, h = size
        self.size = size
        fs = 10.0 * max(min(w / DEFAULT_SIZE[0], h / DEFAULT_SIZE[1]), 0.3)
        self.fs = fs
        fig = Figure(figsize=(w / _DPI, h / _DPI), dpi=_DPI)
        self.canvas = FigureCanvasAgg(fig)
        self.fig = fig
        lw = fs / 10.0
        self.lw = lw
        colour = {m: _COLOURS[k % len(_COLOURS)] for k, m in enumerate(self.models)}
        self.colour = colour
        # sample spacing fixes the time's decimals: distinct samples read differently
        dt = float(first.t[-1] - first.t[0]) / max(first.t.size - 1, 1)
        self.t_decimals = int(min(max(math.ceil(-math.log10(dt)) if dt > 0 else 2, 1), 6))

        # header: what is drawn, as the command that solves it
        phi_note = f", φ = {self.phi:g}° (the default: coaxial does not use φ)" if self.phi_default else ""
        header = [r.command() for r in results.values()]
        header[-1] += phi_note
        self.header = fig.text(0.005, 0.992, "\n".join(header),
                               ha="left", va="top", fontsize=0.72 * fs, color="0.25")

        # --- the element -------------------------------------------------------------
        # view: the square over the whole solution, from the lattice of arrows out to
        # three times its size (a square sheared beyond runs out of view)
        scene_t = first.t if first.t.size <= _SCENE_SAMPLES else \
            np.unique(np.r_[first.t[:: first.t.size // _SCENE_SAMPLES + 1], first.t[-1]])
        whole = element_frames(results, scene_t, phi=self.phi, extent=_EXTENT)
        reach = max(float(np.max(np.abs(whole.square_x))), float(np.max(np.abs(whole.square_y))))
        arrow_reach = float(np.max(np.abs(whole.arrows)))
        half = min(max(reach, arrow_reach, _EXTENT) * 1.06, 3.0 * _EXTENT)
        self.arrow_scale = whole.arrow_scale
        self.cross_len = {"D": 2.0 * 1.25, "T": 2.0 * 1.05, "S": 2.0 * 0.9}
        # the panels' boxes here are provisional: _place fits them around the texts
        ax = fig.add_axes((0.055, 0.17, 0.27, 0.80 - 0.17))
        self.views = {"element": (-half, half, -half, half)}
        ax.set_xlabel("X [-]", fontsize=fs)
        ax.set_ylabel("Y [-]", fontsize=fs)
        ax.tick_params(labelsize=0.8 * fs, width=0.6 * lw, length=3 * lw)
        ax.grid(True, lw=0.3 * lw, alpha=0.4)
        self.ax_el = ax
        self.square = Polygon(np.zeros((5, 2)), closed=True, facecolor="0.88", edgecolor="0.35",
                              lw=1.2 * lw, zorder=1)
        ax.add_patch(self.square)
        self.quiver = ax.quiver(whole.arrows[0, 0], whole.arrows[0, 1], np.zeros(whole.arrows.shape[2]),
                                np.zeros(whole.arrows.shape[2]), angles="xy", scale_units="xy",
                                scale=1.0, color="0.45", width=0.004, headwidth=4, headlength=5,
                                zorder=2)
        self.wedges = []
        if self.band is not None:
            for _ in range(2):
                wdg = Wedge((0.0, 0.0), 1.25, 0.0, 1.0, facecolor=_BAND_COLOUR, alpha=0.3,
                            edgecolor=_BAND_COLOUR, lw=0.8 * lw, zorder=3)
                ax.add_patch(wdg)
                self.wedges.append(wdg)
        # the strain-rate cross is the longest: it shows beyond a coaxial stress cross on top
        self.d_major, = ax.plot([], [], color="k", lw=2.2 * lw, zorder=4.5, solid_capstyle="butt")
        self.d_minor, = ax.plot([], [], color="k", lw=1.0 * lw, zorder=4.5, solid_capstyle="butt")
        self.t_lines = {}
        for m in self.models:
            c = colour[m]
            s3, = ax.plot([], [], color=c, lw=2.2 * lw, zorder=6, solid_capstyle="butt")
            s1, = ax.plot([], [], color=c, lw=1.0 * lw, zorder=6, solid_capstyle="butt")
            slip, = ax.plot([], [], color=c, lw=1.1 * lw, ls=(0, (4, 3)), zorder=4)
            self.t_lines[m] = (s3, s1, slip)
        self.title = ax.set_title("", fontsize=fs, loc="left", pad=4 * lw)
        self.title_wrap = False

        # --- the stress circle ----------------------------------------------------------
        sx = fig.add_axes((0.40, 0.585, 0.25, 0.315))
        st0 = stress_state(0.0, self.phi)
        c0, r0 = float(st0.centre), float(st0.radius)
        self.views["stress"] = (0.0, (c0 + r0) * 1.1, -1.2 * r0, 1.2 * r0)
        _equal_limits(sx, size, *self.views["stress"])
        sx.set_xlabel("σ/p [-] (compression +)", fontsize=0.9 * fs, labelpad=1)
        sx.set_ylabel("τ/p [-]", fontsize=0.9 * fs, labelpad=1)
        sx.set_title(f"stress at yield, φ = {self.phi:g}°", fontsize=0.9 * fs, pad=3 * lw)
        sx.tick_params(labelsize=0.75 * fs, width=0.6 * lw, length=3 * lw)
        sx.axhline(0.0, color="0.6", lw=0.5 * lw)
        sx.grid(True, lw=0.3 * lw, alpha=0.4)
        self.coulomb_lines = []  # their ends beyond the view are set by _place
        for (n, tau) in coulomb_points(self.phi):
            r = math.hypot(n, tau)
            line, = sx.plot([], [], color="0.3", lw=0.9 * lw)
            self.coulomb_lines.append((line, n / r, tau / r))
            sx.plot([n], [tau], "o", color="0.3", ms=2.5 * lw)
        self.coulomb = coulomb_points(self.phi)
        self.s_circle = Circle((c0, 0.0), r0, fill=False, color="0.2", lw=1.2 * lw)
        sx.add_patch(self.s_circle)
        self.s_art = {}
        for m in self.models:
            c = colour[m]
            rays, = sx.plot([], [], color=c, lw=0.9 * lw, ls=(0, (4, 3)))
            xline, = sx.plot([], [], color=c, lw=0.7 * lw, ls=":")
            pole, = sx.plot([], [], "o", color=c, ms=4 * lw)
            xpt, = sx.plot([], [], "s", mfc="white", mec=c, ms=3.5 * lw, mew=lw)
            ptxt = sx.text(0, 0, "P", color=c, fontsize=0.8 * fs, ha="left", va="bottom")
            xtxt = sx.text(0, 0, "X", color=c, fontsize=0.8 * fs, ha="left", va="bottom")
            self.s_art[m] = (rays, xline, pole, xpt, ptxt, xtxt)
        if self.band is not None:
            self.band_arc, = sx.plot([], [], color=_BAND_COLOUR, lw=3.0 * lw, alpha=0.8,
                                     solid_capstyle="round")
        self.ax_s = sx

        # --- the strain-rate circle ------------------------------------------------------
        rx = fig.add_axes((0.40, 0.135, 0.25, 0.315))
        rmax = float(np.max(whole.rate.radius))
        cmax = float(np.max(np.abs(whole.rate.centre)))
        span = max(rmax + cmax, 1e-300) * 1.2
        self.views["rate"] = (-span, span, -span, span)
        _equal_limits(rx, size, *self.views["rate"])
        rx.set_xlabel("D_n [1/s] (extension +)", fontsize=0.9 * fs, labelpad=1)
        rx.set_ylabel("D_s [1/s]", fontsize=0.9 * fs, labelpad=1)
        rx.set_title("strain rate", fontsize=0.9 * fs, pad=3 * lw)
        rx.tick_params(labelsize=0.75 * fs, width=0.6 * lw, length=3 * lw)
        rx.axhline(0.0, color="0.6", lw=0.5 * lw)
        rx.axvline(0.0, color="0.6", lw=0.5 * lw)
        rx.grid(True, lw=0.3 * lw, alpha=0.4)
        self.r_circle = Circle((0.0, 0.0), rmax, fill=False, color="k", lw=1.2 * lw)
        rx.add_patch(self.r_circle)
        self.r_xline, = rx.plot([], [], color="k", lw=0.7 * lw, ls=":")
        self.r_pole, = rx.plot([], [], "o", color="k", ms=4 * lw)
        self.r_x, = rx.plot([], [], "s", mfc="white", mec="k", ms=3.5 * lw, mew=lw)
        self.r_ptxt = rx.text(0, 0, "P", fontsize=0.8 * fs, ha="left", va="bottom")
        self.r_xtxt = rx.text(0, 0, "X", fontsize=0.8 * fs, ha="left", va="bottom")
        self.ax_r = rx

        # --- theta_T against theta_D ------------------------------------------------------
        px = fig.add_axes((0.735, 0.17, 0.25, 0.80 - 0.17))
        tD = np.asarray(first.theta_D, dtype=float)
        turns = float(np.ptp(tD)) > 1e-9
        self.x_is_theta_D = turns
        x = tD if turns else np.asarray(first.t, dtype=float)
        self.x_whole = x
        ys = [tD]
        if self.band is not None:
            px.fill_between(x, self.band.theta_T_lower, self.band.theta_T_upper, color=_BAND_COLOUR,
                            alpha=0.3, lw=0)
            ys += [np.asarray(self.band.theta_T_lower), np.asarray(self.band.theta_T_upper)]
        px.plot(x, tD, color="0.4", lw=0.8 * lw, ls="--")
        for m in self.models:
            th = _masked_nan(results[m].theta_T)
            px.plot(x, th, color=colour[m], lw=1.3 * lw)
            ys.append(th)
        allv = np.concatenate([np.ravel(v) for v in ys])
        allv = allv[np.isfinite(allv)]
        lo, hi = float(allv.min()), float(allv.max())
        pad = max(0.05 * (hi - lo), 5.0)
        px.set_ylim(lo - pad, hi + pad)
        px.set_xlim(float(x[0]), float(x[-1]))  # time runs to the right
        if turns:
            spanD = abs(float(tD[-1] - tD[0]))
            if spanD >= 90:
                step = 45 if spanD <= 400 else 90
                a, b = sorted((float(tD[0]), float(tD[-1])))
                px.set_xticks(np.arange(math.ceil(a / step) * step, b + 1e-9, step))
            px.set_xlabel("θ_D [°] (time runs →)", fontsize=0.9 * fs)
        else:
            px.set_xlabel(f"t [s] (θ_D = {tD[0]:.4g}° throughout)", fontsize=0.9 * fs)
        px.set_ylabel("θ_T [°]", fontsize=0.9 * fs, labelpad=1)
        px.set_title("θ_T against θ_D" if turns else "θ_T against t", fontsize=0.9 * fs, pad=3 * lw)
        px.tick_params(labelsize=0.75 * fs, width=0.6 * lw, length=3 * lw)
        px.grid(True, lw=0.3 * lw, alpha=0.4)
        self.p_vline = px.axvline(float(x[0]), color="0.3", lw=0.8 * lw)
        self.p_marks = {m: px.plot([], [], "o", color=colour[m], ms=5 * lw, zorder=5)[0]
                        for m in self.models}
        if self.band is not None:
            self.p_band, = px.plot([], [], color=_BAND_COLOUR, lw=3.0 * lw, zorder=4)
        self.ax_p = px

        # --- legend ---------------------------------------------------------------------
        from matplotlib.legend_handler import HandlerTuple
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch

        handles = [Patch(facecolor="0.88", edgecolor="0.35", label="element, F(t) × unit square"),
                   Line2D([], [], color="0.45", marker=">", ms=3 * lw, lw=lw,
                          label=f"velocity v = L x (over {whole.arrow_scale:.3g} s)"),
                   Line2D([], [], color="k", lw=2.2 * lw, label="strain-rate axes θ_D (thick: major "
                          "stretching)")]
        labels = [h.get_label() for h in handles]
        for m in self.models:
            handles.append((Line2D([], [], color=colour[m], lw=2.2 * lw),
                            Line2D([], [], color=colour[m], lw=1.1 * lw, ls=(0, (4, 3)))))
            labels.append(f"{m}: stress axes θ_T (thick: σ₃, thin: σ₁), slip lines S1, S2 = "
                          f"θ_T ∓ (45° + φ/2) dashed")
        extra = [Line2D([], [], color="0.4", lw=0.8 * lw, ls="--", label="coaxial, θ_T = θ_D"),
                 Line2D([], [], color="0.3", marker="o", ls="", ms=3 * lw,
                        label="Mohr: pole P, □ X-face, ● Coulomb contact")]
        if self.band is not None:
            extra.insert(0, Patch(facecolor=_BAND_COLOUR, alpha=0.3, edgecolor=_BAND_COLOUR,
                                  label="free-rotating: admissible θ_T, θ_D ∓ φ/2"))
        handles += extra
        labels += [h.get_label() for h in extra]

        def legend(fontsize):
            return fig.legend(handles=handles, labels=labels,
                              handler_map={tuple: HandlerTuple(ndivide=None)},
                              loc="lower left", bbox_to_anchor=(0.0, 0.0), ncols=3,
                              fontsize=fontsize, frameon=False, handlelength=2.2,
                              columnspacing=1.2, borderaxespad=0.2, handletextpad=0.5,
                              labelspacing=0.25)

        self.legend = legend(0.7 * fs)
        self._place(legend)

        # blitting: everything that moves is drawn per frame over the still background
        moving = [self.square, self.quiver, *self.wedges, self.d_major, self.d_minor, self.title,
                  self.s_circle, self.r_circle, self.r_xline, self.r_pole, self.r_x, self.r_ptxt,
                  self.r_xtxt, self.p_vline, *self.p_marks.values()]
        for m in self.models:
            moving += [*self.t_lines[m], *self.s_art[m]]
        if self.band is not None:
            moving += [self.band_arc, self.p_band]
        order = {id(a): n for n, a in enumerate(fig.axes)}
        self.moving = sorted(moving, key=lambda a: (order[id(a.axes)], a.get_zorder()))
        for a in self.moving:
            a.set_animated(True)
        self.canvas.draw()
        self.background = self.canvas.copy_from_bbox(fig.bbox)

    # ----------------------------------------------------------------------------------
    def draw(self, fr, k):
        """Move every artist to frame ``k`` of the :class:`ElementFrames` ``fr``; return the
        frame as an (H, W, 3) uint8 array."""
        self.square.set_xy(np.column_stack([fr.square_x[k], fr.square_y[k]]))
        a = fr.arrows[k]
        self.quiver.set_offsets(np.column_stack([a[0], a[1]]))
        # one arrow scale for the whole solution (element_frames scales to the frames asked for)
        rescale = self.arrow_scale / fr.arrow_scale
        self.quiver.set_UVC((a[2] - a[0]) * rescale, (a[3] - a[1]) * rescale)
        tD = float(fr.theta_D[k])
        for line, th in ((self.d_major, tD), (self.d_minor, tD + 90.0)):
            x0, y0, x1, y1 = axis_segments(th, self.cross_len["D"])
            line.set_data([x0, x1], [y0, y1])
        lines = [self._time_line(float(fr.t[k]), tD)]
        idx = int(np.searchsorted(self.first.t, fr.t[k]))
        for m in self.models:
            thT = float(fr.theta_T[m][k])
            st = stress_state(thT, fr.phi)
            s3, s1, slip = self.t_lines[m]
            for line, th in ((s3, st.theta_3), (s1, st.theta_1)):
                x0, y0, x1, y1 = axis_segments(th, self.cross_len["T"])
                line.set_data([x0, x1], [y0, y1])
            S1, S2 = fr.slip[m]
            xs, ys = [], []
            for th in (S1[k], S2[k]):
                x0, y0, x1, y1 = axis_segments(th, self.cross_len["S"])
                xs += [x0, x1, np.nan]
                ys += [y0, y1, np.nan]
            slip.set_data(xs, ys)
            i = float(_masked_nan(self.results[m].i)[idx])
            lines.append(self._model_line(m, thT, i))
            # stress circle: pole, X-face, and the pole's lines to the faces of S1, S2
            mc = fr.stress[m]
            rays, xline, pole, xpt, ptxt, xtxt = self.s_art[m]
            pn, ps = float(mc.pole_normal[k]), float(mc.pole_shear[k])
            xn, xsh = float(mc.x_normal[k]), float(mc.x_shear[k])
            (n1, t1), (n2, t2) = self.coulomb
            rays.set_data([n1, pn, n2], [t1, ps, t2])
            xline.set_data([pn, xn], [ps, xsh])
            pole.set_data([pn], [ps])
            xpt.set_data([xn], [xsh])
            ok = np.isfinite(pn)
            ptxt.set_position((pn, ps) if ok else (0.0, 0.0))
            xtxt.set_position((xn, xsh) if ok else (0.0, 0.0))
            ptxt.set_visible(bool(ok))
            xtxt.set_visible(bool(ok))
            self.p_marks[m].set_data([self._x_at(fr, k)], [thT])
        if self.band is not None:
            lo, hi = (float(v) for v in fr.wedge[k])
            for wdg, base in zip(self.wedges, (0.0, 180.0)):
                wdg.set_theta1(lo + base)
                wdg.set_theta2(hi + base)
            lines.append(self._band_line(lo, hi, fr.phi))
            arc = stress_state(np.linspace(lo, hi, 41), fr.phi)
            circ = mohr_circle(arc.sigma11, arc.sigma22, arc.sigma12)
            self.band_arc.set_data(circ.pole_normal, circ.pole_shear)
            xk = self._x_at(fr, k)
            self.p_band.set_data([xk, xk], [lo, hi])
        self.title.set_text("\n".join(self._wrapped(lines)))
        rc = fr.rate
        self.r_circle.set_center((float(rc.centre[k]), 0.0))
        self.r_circle.set_radius(float(rc.radius[k]))
        pn, ps = float(rc.pole_normal[k]), float(rc.pole_shear[k])
        xn, xsh = float(rc.x_normal[k]), float(rc.x_shear[k])
        self.r_xline.set_data([pn, xn], [ps, xsh])
        self.r_pole.set_data([pn], [ps])
        self.r_x.set_data([xn], [xsh])
        self.r_ptxt.set_position((pn, ps))
        self.r_xtxt.set_position((xn, xsh))
        xk = self._x_at(fr, k)
        self.p_vline.set_xdata([xk, xk])
        self.canvas.restore_region(self.background)
        for a in self.moving:
            self.fig.draw_artist(a)
        buf = np.asarray(self.canvas.buffer_rgba())
        return np.array(buf[..., :3])

    # --- the element's title, a line per model ------------------------------------------
    def _time_line(self, t, theta_D):
        return f"t = {t:.{self.t_decimals}f} s,  θ_D = {_fmt_angle(theta_D)}"

    def _model_line(self, m, theta_T, i):
        name = f"{m}: " if len(self.results) > 1 else ""
        return (f"{name}θ_T = {_fmt_angle(theta_T)},  i = {_fmt_angle(i)}" if np.isfinite(theta_T)
                else f"{name}θ_T: no real solution at this t")

    def _band_line(self, lo, hi, phi):
        name = "free-rotating: " if len(self.results) > 1 else ""
        return f"{name}θ_T ∈ [{lo:.1f}°, {hi:.1f}°],  |i| ≤ φ/2 = {0.5 * phi:g}°"

    def _wrapped(self, lines):
        """The title's lines, each in two (after its first ",  ", else its last ": ") when
        the element panel is too narrow for them whole (``title_wrap``)."""
        if not self.title_wrap:
            return list(lines)
        out = []
        for line in lines:
            head, sep, tail = line.partition(",  ")
            if not sep:
                head, sep, tail = line.rpartition(": ")
            out += [head + sep.rstrip(), "    " + tail] if sep else [line]
        return out

    def _title_slots(self):
        """Each line of the element's title as the candidates for its widest: the strings
        :meth:`draw` makes of the results' extreme numbers (angles [deg], times [s])."""
        first = self.first
        times = (float(first.t[0]), float(first.t[-1]))
        tD = _extremes(first.theta_D)
        slots = [[self._time_line(t, d) for t in times for d in tD]]
        for m in self.models:
            r = self.results[m]
            thT = _masked_nan(r.theta_T)
            slot = [self._model_line(m, a, b) for a in _extremes(thT) for b in _extremes(r.i)]
            if not np.all(np.isfinite(thT)):
                slot.append(self._model_line(m, np.nan, np.nan))
            slots.append(slot)
        if self.band is not None:
            slots.append([self._band_line(d - 0.5 * self.phi, d + 0.5 * self.phi, self.phi)
                          for d in tD])
        return slots

    # --- layout ---------------------------------------------------------------------------
    def _place(self, legend):
        """Fit the panels around the texts, measured once with the figure's renderer (the
        rule of the class docstring), and set the limits that follow the panels' boxes.
        ``legend(fontsize)`` makes the figure's legend at a font size [pt]."""
        w, h = self.size
        fs = self.fs
        r = self.canvas.get_renderer()
        gap = 0.4 * fs * _DPI / 72.0  # between a text and its neighbour [px]

        def width(text, line=None):
            def measure(size):
                text.set_fontsize(size)
                if line is not None:
                    text.set_text(line)
                return text.get_window_extent(r).width
            return measure

        def title_room(ax, title=None):  # from the axes' top to its title's top [px]
            return (title or ax.title).get_window_extent(r).y1 - ax.bbox.y1

        def below(ax):  # from the axes' bottom to its x-axis labels' bottom [px]
            return ax.bbox.y0 - ax.xaxis.get_tightbbox(r).y0

        # the header and the legend: within the figure's width
        margin = self.header.get_window_extent(r).x0
        self.header.set_fontsize(_fitted(width(self.header), self.header.get_fontsize(),
                                         w - 2.0 * margin))

        def legend_width(size):  # with its margins on both sides [px]
            if size != self.legend.get_texts()[0].get_fontsize():
                self.legend.remove()
                self.legend = legend(size)
            box = self.legend.get_window_extent(r)
            return box.x1 + box.x0

        legend_width(_fitted(legend_width, 0.7 * fs, w))
        header_y0 = self.header.get_window_extent(r).y0
        legend_y1 = self.legend.get_window_extent(r).y1

        # the middle panels: one height, the stress circle's title below the header, the
        # strain rate's x-axis labels above the legend
        sx, rx = self.ax_s, self.ax_r
        top = min(0.90 * h, header_y0 - gap - title_room(sx))
        bottom = max(0.135 * h, legend_y1 + gap + below(rx))
        between = max(0.135 * h, below(sx) + title_room(rx) + 2.0 * gap)
        height = 0.5 * (top - bottom - between)
        sx.set_position((0.40, (top - height) / h, 0.25, height / h))
        rx.set_position((0.40, bottom / h, 0.25, height / h))
        _equal_limits(sx, self.size, *self.views["stress"])
        _equal_limits(rx, self.size, *self.views["rate"])
        reach = sx.get_xlim()[1] * 3.0
        for line, cx, cy in self.coulomb_lines:
            line.set_data([0.0, cx * reach], [0.0, cy * reach])

        # the element's title: its widest line within the room left of the stress panel
        # (the element's left edge first: its y-axis labels within the figure)
        el, tp = self.ax_el, self.ax_p
        left = max(0.055 * w, el.bbox.x0 - el.yaxis.get_tightbbox(r).x0 + margin)
        right = 0.325 * w
        el.set_position((left / w, 0.17, (right - left) / w, 0.80 - 0.17))
        room = sx.yaxis.get_tightbbox(r).x0 - gap - el.bbox.x0
        slots = self._title_slots()

        def widest(size):
            return max(width(self.title, part)(size)
                       for slot in slots for line in slot for part in self._wrapped([line]))

        size = _fitted(widest, fs, room)
        if size < 0.75 * fs:
            self.title_wrap = True
            size = _fitted(widest, fs, room)
        self.title.set_fontsize(size)
        rise = title_room(tp)
        for k in (0, -1):
            self.title.set_text("\n".join(self._wrapped([slot[k] for slot in slots])))
            rise = max(rise, title_room(el, self.title))  # the element's title is on the left
        self.title.set_text("")

        # the element and theta_T panels: their titles below the header, their x-axis
        # labels above the legend
        top = min(0.80 * h, header_y0 - gap - rise)
        bottom = max(0.17 * h, legend_y1 + gap + max(below(el), below(tp)))
        for ax, x0, x1 in ((el, left, right), (tp, 0.735 * w, 0.985 * w)):
            ax.set_position((x0 / w, bottom / h, (x1 - x0) / w, (top - bottom) / h))
        _equal_limits(el, self.size, *self.views["element"])

    def _x_at(self, fr, k):
        return float(fr.theta_D[k]) if self.x_is_theta_D else float(fr.t[k])

    def close(self):
        self.fig.clear()


def render_frame(source, t=0.0, *, size=DEFAULT_SIZE, **solve_kwargs):
    """Draw one frame of the animation: the element, its Mohr circles and theta_T(theta_D).

    Parameters
    ----------
    source : str, Result or Mapping[str, Result]
        A model name (solved here with ``solve_kwargs``), one result of :func:`rpam.solve`,
        or ``{model: result}`` of one flow on the same sample times (several models are
        drawn together, each in its colour).
    t : float
        Time of the frame [s], within the solution's span; the sample nearest to it is drawn.
        Default 0 (the animation's first frame).
    size : (int, int) or str
        Width and height [px], e.g. ``(1200, 600)`` or ``"1200x600"``: each 200..2400,
        at most 2400 x 1600 pixels in all.
    **solve_kwargs
        With a model name: the settings of :func:`rpam.solve` (``phi`` [deg], ``h``,
        ``theta0`` [deg], ``A`` [1/s], ``omega`` [rad/s], ``t_end`` [s], ...).

    Returns
    -------
    ndarray (H, W, 3) of uint8
        The frame's RGB pixels, exactly those ``rpam animate --out frame.png --t T`` writes.

    Raises
    ------
    ParameterError
        For a size, t or solve setting outside its range.
    """
    size = _check_size(size)
    results = _results_of(source, solve_kwargs)
    t = _check_t(t, results)
    scene = _Scene(results, size)
    try:
        fr = element_frames(results, [t], phi=scene.phi, extent=_EXTENT)
        return scene.draw(fr, 0)
    finally:
        scene.close()


def _iter_frames(results, size, frames, progress=None):
    """The animation's frames as RGB arrays, one at a time (``progress(k, n)`` after each)."""
    times = frame_times(results, frames)
    scene = _Scene(results, size)
    try:
        fr = element_frames(results, times, phi=scene.phi, extent=_EXTENT)
        for k in range(len(fr)):
            yield scene.draw(fr, k)
            if progress is not None:
                progress(k + 1, len(fr))
    finally:
        scene.close()


def _write_atomic(path, write):
    """Call ``write(fh)`` on a temporary file beside ``path``, fsync, then rename onto it;
    on any failure the temporary goes and nothing is left under ``path``
    (:func:`rpam._solving.result.write_atomic`)."""
    return write_atomic(path, write, binary=True, suffix=os.path.splitext(os.fspath(path))[1])


def _write_png(fh, rgb):
    from PIL import Image

    Image.fromarray(rgb, "RGB").save(fh, format="PNG")


class _Nearest:
    """Each pixel's nearest palette colour (exact, in RGB), remembered over the frames: a
    frame holds a few thousand colours, nearly all of them in the frame before."""

    def __init__(self, palette):
        self.palette = np.asarray(palette, dtype=np.int32).reshape(-1, 3)
        self.lut = np.zeros(1 << 24, dtype=np.uint8)
        self.known = np.zeros(1 << 24, dtype=bool)

    def __call__(self, rgb):
        packed = (rgb[..., 0].astype(np.int32) << 16) | (rgb[..., 1].astype(np.int32) << 8) | rgb[..., 2]
        new = np.unique(packed[~self.known[packed]])
        if new.size:
            c = np.stack([new >> 16, (new >> 8) & 255, new & 255], axis=1)
            d = ((c[:, None, :] - self.palette[None, :, :]) ** 2).sum(axis=2)
            self.lut[new] = d.argmin(axis=1)
            self.known[new] = True
        return self.lut[packed]


def _write_gif(fh, frames, fps):
    """A looping GIF written one frame at a time, all on one palette (the first frame's 256
    median-cut colours, each pixel to its nearest, no dither): exactly one GIF frame per
    frame drawn. After the first, a frame holds only the box of pixels that changed, the
    unchanged ones in it transparent (a palette index the box does not use), drawn over the
    previous frame (disposal 1)."""
    from PIL import GifImagePlugin, Image

    delay_ms = 10 * max(int(round(100.0 / fps)), 1)  # GIF delays are in 1/100 s
    palette = previous = None
    for rgb in frames:
        if palette is None:
            q = Image.fromarray(rgb, "RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT,
                                                    dither=Image.Dither.NONE)
            flat = q.getpalette()
            palette = _Nearest(flat)
        index = palette(rgb)
        if previous is None:
            p = Image.fromarray(index, "L").convert("P")
            p.putpalette(flat)
            header, _ = GifImagePlugin.getheader(p.copy(), None, {"loop": 0, "duration": delay_ms})
            for block in header:
                fh.write(block)
            offset, extra = (0, 0), {}
        else:
            changed = index != previous
            rows, cols = np.flatnonzero(changed.any(axis=1)), np.flatnonzero(changed.any(axis=0))
            if rows.size == 0:  # the same picture again: one pixel, so the frame still counts
                rows = cols = np.array([0])
            y0, y1, x0, x1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
            box = index[y0:y1, x0:x1].copy()
            unused = np.flatnonzero(np.bincount(box.ravel(), minlength=256) == 0)
            extra = {"disposal": 1}
            if unused.size:
                box[~changed[y0:y1, x0:x1]] = unused[-1]
                extra["transparency"] = int(unused[-1])
            p = Image.fromarray(box, "L").convert("P")
            p.putpalette(flat)
            offset = (int(x0), int(y0))
        for block in GifImagePlugin.getdata(p, offset, duration=delay_ms, **extra):
            fh.write(block)
        previous = index
    fh.write(b";")


def animate(source, out, *, fps=DEFAULT_FPS, frames=DEFAULT_FRAMES, size=DEFAULT_SIZE, t=None,
            progress=None, **solve_kwargs):
    """Write the animation of a solution as a GIF, or one of its frames as a PNG.

    Parameters
    ----------
    source : str, Result or Mapping[str, Result]
        A model name (solved here with ``solve_kwargs``), a result of :func:`rpam.solve`,
        or ``{model: result}`` of one flow on the same sample times.
    out : str or path
        The file to write, ending in ``.gif`` (the animation over the whole solution) or
        ``.png`` (the frame at ``t``). Written through a temporary file in the same folder
        and renamed: on any failure nothing is left under ``out`` and an earlier file of
        that name is kept.
    fps : float
        Frames per second of the GIF [1/s], 1 <= fps <= 60 (GIF delays are whole 1/100 s:
        the delay is round(100/fps) / 100 s).
    frames : int
        Number of frames of the GIF, 2 <= frames <= 600 and at most the solution's number of
        samples; they are evenly spaced in time from 0 to t_end.
    size : (int, int) or str
        Width and height [px] of each frame, e.g. ``(1200, 600)`` or ``"1200x600"``: each
        200..2400, at most 2400 x 1600 pixels in all.
    t : float, optional
        With a ``.png``: the frame's time [s] within the solution's span (default 0, the GIF's
        first frame). Refused with a ``.gif``.
    progress : callable, optional
        ``progress(k, n)`` after each of the n frames of a GIF is drawn (k = 1..n).
    **solve_kwargs
        With a model name: the settings of :func:`rpam.solve`.

    Returns
    -------
    str
        ``out``.

    Raises
    ------
    ParameterError
        For any setting outside its range (the message names it, its value and the range).
    OSError
        When the file cannot be written (nothing is left under ``out``).
    """
    kind = _check_out(out, t)
    if kind == "gif":
        fps = _check_fps(fps)
        _check_frames(frames)
    size = _check_size(size)
    results = _results_of(source, solve_kwargs)
    if kind == "png":
        t = 0.0 if t is None else t
        rgb = render_frame(results, t, size=size)
        return _write_atomic(out, lambda fh: _write_png(fh, rgb))
    frame_times(results, frames)  # refuse more frames than samples before a file is opened
    return _write_atomic(out, lambda fh: _write_gif(fh, _iter_frames(results, size, frames, progress), fps))
