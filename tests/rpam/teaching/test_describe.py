"""rpam.describe_plots: the explorer's text alternatives of its plots, from rpam's classifier
and averaged i (issue 32 item 4), never typed in."""

from __future__ import annotations

import pytest

import rpam


def test_locked_and_slipping_curves_are_told_with_rpams_numbers():
    v = rpam.explore(["double-shearing", "revised-double-shearing", "free-rotating"], phi=35.0, h=2.0)
    d = rpam.describe_plots(v)
    assert set(d) == {"strain", "theta", "i"}
    mean = rpam.window_mean_i(v.result("revised-double-shearing"), (120.0, 360.0))
    assert f"Revised double-shearing (h = 2): θ_T locks to θ_D with mean deviation {mean:.1f}°" in d["theta"]
    ds = v.result("double-shearing")
    resp = rpam.classify(ds)
    assert resp.state == "slipping"
    behind = -float(ds.i[-1])
    assert f"Double-shearing (Spencer) slips: θ_T falls {behind:.0f}° behind θ_D over 20 s" in d["theta"]
    assert f"({resp.slips} whole slip" in d["theta"]
    assert "θ_D ± 17.5°" in d["theta"] and "±17.5°" in d["i"]
    assert d["i"].startswith("Deviation i = θ_D − θ_T against t from 0 to 20 s.")


def test_the_text_follows_the_view():
    a = rpam.describe_plots(rpam.explore(["revised-double-shearing"], h=2.0))["theta"]
    b = rpam.describe_plots(rpam.explore(["revised-double-shearing"], h=0.5))["theta"]
    assert a != b and "(h = 0.5)" in b
    r = rpam.explore(["revised-double-shearing"], h=0.5).result("revised-double-shearing")
    assert rpam.classify(r).state == "slipping" and "(h = 0.5) slips" in b and "locks" not in b


def test_families_no_solution_and_other_flows():
    v = rpam.explore(["revised-double-shearing", "cosserat"], phi=40.0, family="h", values=[1.0, 3.0])
    d = rpam.describe_plots(v, x_axis="theta_D")
    assert "(h = 1)" in d["theta"] and "(h = 3)" in d["theta"]
    assert "Cosserat-type: no real solution" in d["theta"]
    assert "against θ_D from 45° to -315°" in d["i"]
    s = rpam.describe_plots(rpam.explore(["coaxial"], flow="simple-shear", gamma_dot=0.01))
    assert "simple-shear flow" in s["strain"] and "locks" not in s["theta"]
    with pytest.raises(rpam.ParameterError, match="x_axis"):
        rpam.describe_plots(v, x_axis="i")
