"""The models told apart without colour vision of every kind (issue 32 item 4): their colours
checked under simulated deuteranopia, protanopia and tritanopia, their contrast on the plots'
white, the shades of a family, and each model's own dash pattern (and marker) in the plots, the
legends, the Element view and the lock map.

The colour science is written here, so that the test needs no package: the simulation is
Machado, Oliveira & Fernandes (2009), "A physiologically-based model for simulation of color
vision deficiency", IEEE TVCG 15(6), their severity-1.0 matrices applied to linear-light sRGB
(then clipped to the gamut); the distance is CIEDE2000 (Sharma, Wu & Dalal 2005) in CIELAB
under D65, checked against Sharma's published test pairs; the contrast is WCAG 2's.

The bounds:

- **ΔE00 ≥ 10 between every two models' colours, with normal vision and under each of the
  three simulations.** A ΔE00 of about 1 is a just-noticeable difference between two large
  patches side by side; the curves are 2 px lines, apart, in a crowded plot, named in a legend
  whose icons are 30 px long, where a difference has to be seen at a glance, not found by
  comparison: ten times the threshold. It is also what a proven colour-universal palette
  reaches (Okabe–Ito's five darker colours: 12.2 at worst, under protanopia), whereas the
  previous palette failed it (its blue and purple 2.9 apart under protanopia; checked below,
  so the test can fail). Dichromacy at full severity is the hardest case; anomalous
  trichromats (the common case) see larger differences.
- **Contrast ≥ 3:1 against the white plot background** for every line colour and every shade
  of a family: WCAG 2.2 success criterion 1.4.11 (non-text contrast) for the parts of a graphic
  needed to understand it.
- Colour is never the only cue (WCAG 1.4.1): each model has its own dash pattern (no two alike,
  nor one a shift of another), drawn in its lines and legend icons, and its own marker where a
  model is a point.
"""

from itertools import combinations

import numpy as np
import pytest

pytest.importorskip("panel")
from rpam_explorer.views import plots  # noqa: E402
from rpam_explorer.views.plots import COLOURS, DASHES, MARKERS, MODEL_ORDER, shades  # noqa: E402

#: Machado et al. 2009, severity 1.0 (their Table 1), for linear RGB.
MACHADO = {
    "deuteranopia": [[0.367322, 0.860646, -0.227968],
                     [0.280085, 0.672501, 0.047413],
                     [-0.011820, 0.042940, 0.968881]],
    "protanopia": [[0.152286, 1.052583, -0.204868],
                   [0.114503, 0.786281, 0.099216],
                   [-0.003882, -0.048116, 1.051998]],
    "tritanopia": [[1.255528, -0.076749, -0.178779],
                   [-0.078411, 0.930809, 0.147602],
                   [0.004733, 0.691367, 0.303900]],
}
VISIONS = (None, *MACHADO)  # None: normal vision
DE_MIN = 10.0
CONTRAST_MIN = 3.0
WHITE = "#ffffff"
#: sRGB (D65) linear RGB -> XYZ
_XYZ = np.array([[0.4124564, 0.3575761, 0.1804375],
                 [0.2126729, 0.7151522, 0.0721750],
                 [0.0193339, 0.1191920, 0.9503041]])


def linear(colour):
    c = np.array([int(colour[k:k + 2], 16) for k in (1, 3, 5)]) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def simulate(rgb, vision):
    return rgb if vision is None else np.clip(np.array(MACHADO[vision]) @ rgb, 0.0, 1.0)


def lab(rgb):
    xyz = _XYZ @ rgb / (_XYZ @ np.ones(3))  # relative to the white point
    d = 6 / 29
    f = np.where(xyz > d ** 3, np.cbrt(xyz), xyz / (3 * d * d) + 4 / 29)
    return np.array([116 * f[1] - 16, 500 * (f[0] - f[1]), 200 * (f[1] - f[2])])


def ciede2000(lab1, lab2):
    """CIEDE2000 colour difference (kL = kC = kH = 1), as Sharma, Wu & Dalal 2005 write it."""
    (L1, a1, b1), (L2, a2, b2) = lab1, lab2
    c_bar = (np.hypot(a1, b1) + np.hypot(a2, b2)) / 2
    g = 0.5 * (1 - np.sqrt(c_bar ** 7 / (c_bar ** 7 + 25.0 ** 7)))
    a1p, a2p = (1 + g) * a1, (1 + g) * a2
    c1p, c2p = np.hypot(a1p, b1), np.hypot(a2p, b2)
    h1p = np.degrees(np.arctan2(b1, a1p)) % 360 if c1p else 0.0
    h2p = np.degrees(np.arctan2(b2, a2p)) % 360 if c2p else 0.0
    dL, dC = L2 - L1, c2p - c1p
    dh = 0.0 if c1p * c2p == 0 else (h2p - h1p + 180) % 360 - 180
    dH = 2 * np.sqrt(c1p * c2p) * np.sin(np.radians(dh) / 2)
    L_bar, cp_bar = (L1 + L2) / 2, (c1p + c2p) / 2
    if c1p * c2p == 0:
        h_bar = h1p + h2p
    elif abs(h1p - h2p) <= 180:
        h_bar = (h1p + h2p) / 2
    else:
        h_bar = (h1p + h2p + (360 if h1p + h2p < 360 else -360)) / 2
    t = (1 - 0.17 * np.cos(np.radians(h_bar - 30)) + 0.24 * np.cos(np.radians(2 * h_bar))
         + 0.32 * np.cos(np.radians(3 * h_bar + 6)) - 0.20 * np.cos(np.radians(4 * h_bar - 63)))
    d_theta = 30 * np.exp(-(((h_bar - 275) / 25) ** 2))
    r_c = 2 * np.sqrt(cp_bar ** 7 / (cp_bar ** 7 + 25.0 ** 7))
    s_l = 1 + 0.015 * (L_bar - 50) ** 2 / np.sqrt(20 + (L_bar - 50) ** 2)
    s_c, s_h = 1 + 0.045 * cp_bar, 1 + 0.015 * cp_bar * t
    r_t = -np.sin(np.radians(2 * d_theta)) * r_c
    return float(np.sqrt((dL / s_l) ** 2 + (dC / s_c) ** 2 + (dH / s_h) ** 2 + r_t * (dC / s_c) * (dH / s_h)))


def luminance(colour):
    return float(linear(colour) @ [0.2126, 0.7152, 0.0722])


def contrast(a, b=WHITE):
    lo, hi = sorted((luminance(a), luminance(b)))
    return (hi + 0.05) / (lo + 0.05)


def closest_pair(colours, vision):
    """(ΔE00, name, name) of the two closest of ``colours`` ({name: '#rrggbb'}) as ``vision`` sees them."""
    seen = {k: lab(simulate(linear(c), vision)) for k, c in colours.items()}
    return min((ciede2000(seen[a], seen[b]), a, b) for a, b in combinations(colours, 2))


@pytest.mark.parametrize("lab1, lab2, want", [
    # Sharma, Wu & Dalal 2005, Table 1: pairs 1, 2, 7, 13, 17, 25, 34 (the hue-mean and
    # rotation-term branches among them)
    ((50.0, 2.6772, -79.7751), (50.0, 0.0, -82.7485), 2.0425),
    ((50.0, 3.1571, -77.2803), (50.0, 0.0, -82.7485), 2.8615),
    ((50.0, 0.0, 0.0), (50.0, -1.0, 2.0), 2.3669),
    ((50.0, 2.5, 0.0), (50.0, 0.0, -2.5), 4.3065),
    ((50.0, 2.5, 0.0), (73.0, 25.0, -18.0), 27.1492),
    ((60.2574, -34.0099, 36.2677), (60.4626, -34.1751, 39.4387), 1.2644),
    ((2.0776, 0.0795, -1.1350), (0.9033, -0.0636, -0.5514), 0.9082),
])
def test_ciede2000_gives_sharmas_test_values(lab1, lab2, want):
    assert ciede2000(np.array(lab1), np.array(lab2)) == pytest.approx(want, abs=1e-4)
    assert ciede2000(np.array(lab2), np.array(lab1)) == pytest.approx(want, abs=1e-4)


def test_the_simulation_keeps_greys_and_merges_what_dichromats_confuse():
    """The matrices' rows sum to 1 (white and every grey stay as they are). Protanopia's and
    deuteranopia's are of rank 2 (a dichromat has two cone kinds): two colours apart along the
    lost direction, far apart to normal vision, become one; tritanopia (Machado's matrix is not
    a projection) brings blue and green close."""
    for m in MACHADO.values():
        np.testing.assert_allclose(np.sum(m, axis=1), 1.0, atol=1e-5)
    for vision in ("deuteranopia", "protanopia"):
        _, sv, vt = np.linalg.svd(np.array(MACHADO[vision]))
        assert sv[2] < 1e-5 * sv[0]
        grey = np.full(3, 0.25)
        a, b = grey + 0.15 * vt[2], grey - 0.15 * vt[2]  # in gamut: |vt[2]| <= 1
        assert ciede2000(lab(a), lab(b)) > 20
        assert ciede2000(lab(simulate(a, vision)), lab(simulate(b, vision))) < 0.01
    blue, green = "#377eb8", "#4daf4a"  # ColorBrewer's Set1 blue and green
    assert closest_pair({"b": blue, "g": green}, "tritanopia")[0] < closest_pair({"b": blue, "g": green}, None)[0] / 3
    orange, olive = "#b35806", "#5a8b00"
    assert closest_pair({"o": orange, "g": olive}, "deuteranopia")[0] < 2.0 < 40 < closest_pair(
        {"o": orange, "g": olive}, None)[0]


@pytest.mark.parametrize("vision", VISIONS, ids=lambda v: v or "normal")
def test_every_two_models_colours_are_apart_under_each_colour_vision(vision):
    assert set(COLOURS) == set(MODEL_ORDER) and len(set(COLOURS.values())) == len(COLOURS)
    de, a, b = closest_pair(COLOURS, vision)
    print(f"{vision or 'normal'}: closest {a} / {b}, ΔE00 = {de:.1f}")
    assert de >= DE_MIN, f"{a} and {b} are {de:.1f} apart (CIEDE2000) under {vision or 'normal vision'}"


def test_the_bound_fails_the_previous_palette():
    old = {"double-shearing": "#1f5fa8", "revised-double-shearing": "#d95f02", "cosserat": "#1b8a3a",
           "coaxial": "#222222", "free-rotating": "#7b5ea7"}
    de, a, b = closest_pair(old, "protanopia")
    assert de < DE_MIN and {a, b} == {"double-shearing", "free-rotating"}


@pytest.mark.parametrize("n", [1, 2, 3, 5, 9])
def test_a_familys_shades_run_dark_to_light_in_the_models_hue_at_3_to_1(n):
    for m in MODEL_ORDER:
        got = shades(m, n)
        assert len(got) == n and got[-1] == COLOURS[m]
        assert all(contrast(c) >= CONTRAST_MIN for c in got), (m, got)
        lum = [luminance(c) for c in got]
        if m != "coaxial" and n > 1:  # black has no darker shade
            assert all(x < y for x, y in zip(lum, lum[1:])), (m, got)  # dark to light
            # the model's chromaticity kept (its hue): dimmed in linear light
            base = linear(COLOURS[m])
            for c in got:
                rgb = linear(c)
                np.testing.assert_allclose(rgb / rgb.sum(), base / base.sum(), atol=0.02)


def test_every_models_colour_has_3_to_1_on_the_white_plot():
    for m, c in COLOURS.items():
        assert contrast(c) >= CONTRAST_MIN, (m, c, contrast(c))
        print(f"{m}: {c}, {contrast(c):.2f}:1 on white")


def _cycle(dash):
    """A dash pattern as one cycle of on/off lengths (an odd-length one repeats, as in canvas)."""
    d = list(dash)
    return d * 2 if len(d) % 2 else d


def _shifts(cycle):
    """Every pattern that draws as ``cycle`` started elsewhere (by whole on/off pairs)."""
    return {tuple(cycle[k:] + cycle[:k]) for k in range(0, len(cycle), 2)}


def test_every_model_has_its_own_dash_pattern():
    assert set(DASHES) == set(MODEL_ORDER)
    seen = {}
    for m in MODEL_ORDER:
        shifts = _shifts(_cycle(DASHES[m]))
        for other, theirs in seen.items():
            assert not shifts & theirs, f"{m} is dashed as {other}"
        seen[m] = shifts
    assert _shifts(_cycle([2, 4, 6, 4])) & _shifts(_cycle([6, 4, 2, 4]))  # Bokeh's dotdash/dashdot: one
    assert len(set(MARKERS[m] for m in MODEL_ORDER)) == len(MODEL_ORDER)


def _dash(glyph):
    v = glyph.line_dash
    return list(getattr(v, "value", v))


def test_the_lines_and_legend_icons_carry_each_models_colour_and_dash(ex):
    f = ex.figures
    ex.state.family = "phi"  # a family's shades
    for m in MODEL_ORDER:
        for real, stand_in, src in ((f.r_theta[m], f.legend_theta[m], f.src_theta[m]),
                                    (f.r_i[m], f.legend_i[m], f.src_i[m])):
            assert _dash(real.glyph) == _dash(stand_in.glyph) == list(DASHES[m])
            if m in ex.view.curves:
                assert src.data["color"] == shades(m, len(ex.view.curves[m]))
                assert stand_in.glyph.line_color == src.data["color"][0]
    items = {item.renderers[0] for item in f.theta_legend.items}
    assert {f.legend_theta[m] for m in ex.view.curves} <= items
    assert f.theta_legend.glyph_width >= 30 and f.i_legend.glyph_width >= 30  # a cycle or more shown


def test_the_element_axes_and_key_and_the_lock_map_tell_models_apart_by_more_than_colour(ex):
    import rpam
    from rpam_explorer.views import lockmap
    from rpam_explorer.views.element import CROSS_MODELS

    ex.__panel__()
    ex._tabs.active = 1  # the Element tab, built when first shown
    el = ex.element
    cross = el.figures.src_cross.data
    shown = [m for m in CROSS_MODELS if m in ex.view.models]
    assert len(shown) == 4
    assert cross["dash"][:2] == [[], []] and cross["color"][:2] == ["#000000"] * 2  # theta_D's axes
    for k, m in enumerate(shown):
        for j in (2 + 2 * k, 3 + 2 * k):
            assert cross["color"][j] == COLOURS[m] and list(cross["dash"][j]) == DASHES[m]
    key = el.key.object
    for m in shown:
        dash = " ".join(map(str, DASHES[m]))
        assert f'stroke="{COLOURS[m]}"' in key and (not dash or f'stroke-dasharray="{dash}"' in key)
    # the lock map: each rate model by its colour and its marker
    fig = lockmap.LockFigure()
    fig.update(lockmap.lock_points(ex.state.param.values(), lockmap.RATE_MODELS))
    d = fig.src_points.data
    assert d["color"] == [COLOURS[m] for m in lockmap.RATE_MODELS]
    assert d["marker"] == [MARKERS[m] for m in lockmap.RATE_MODELS]
    assert len(set(d["marker"])) == 2 and rpam.MODELS  # two shapes
