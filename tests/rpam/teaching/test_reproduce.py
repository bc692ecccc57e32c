"""`rpam reproduce`: Table 1's digits, every item's files, and the paper's claims in them."""

import numpy as np
import pytest

import rpam
from rpam._cli.main import main
from rpam._teaching.reproduce import ITEMS, format_table1, table1

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def t1():
    return table1()


def test_table1_digits_within_5e_6(t1):
    paper = np.array(rpam.get_preset("table1")["paper_theta_T"])
    diff = t1["theta_T"] - paper
    assert np.all(np.abs(diff) < 5e-6)
    # measured: ours are 0.9e-6 to 1.6e-6 deg above the printed digits at every step
    # (REPRODUCTION.md, Table 1): a constant offset, not an integrator effect
    assert np.all((diff > 0.5e-6) & (diff < 2e-6))


def test_table1_relative_errors_against_the_printed_ones(t1):
    printed = ["0.211129", "0.021064", "0.002104", "2.1e-4", "1.9e-5"]
    paper = np.array(rpam.get_preset("table1")["paper_theta_T"])
    from_paper = np.abs(paper[:-1] - paper[-1]) / paper[-1] * 100
    for ours, theirs, text in zip(t1["relative_error_percent"], from_paper, printed):
        digits = len(text.split("e")[0].replace(".", "").lstrip("0"))
        unit = 10 ** (np.floor(np.log10(float(text))) - digits + 1)
        # the paper's column is its own printed theta_T's relative error, rounded ...
        assert float(f"{theirs:.{digits}g}") == pytest.approx(float(text), rel=1e-12)
        # ... and ours agrees with it to a unit of the last printed digit (0.2111298 vs 0.211129)
        assert abs(ours - float(text)) <= unit


def test_table1_needs_A_002pi(t1):
    assert t1["preset"]["A"] == pytest.approx(0.02 * np.pi)
    # section 4's A = 0.04 pi gives another number altogether
    assert abs(t1["theta_T_A004"] - 52.13) > 5.0


def test_table1_text(t1):
    text = format_table1(t1)
    assert "52.1305245" in text and "52.130523" in text and "0.02 pi" in text


@pytest.fixture(scope="module")
def out_all(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro") / "fresh"  # a folder that does not exist yet
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        status = main(["reproduce", "all", "--out", str(out)])
    return status, out, buf.getvalue()


def test_reproduce_all_writes_every_file(out_all):
    status, out, text = out_all
    assert status == 0
    for name in ITEMS:
        png = out / f"{name}.png"
        assert (out / f"{name}.csv").stat().st_size > 200
        assert png.read_bytes()[:8] == PNG and 10_000 < png.stat().st_size < 250_000
    for name in ("fig2a", "fig2b", "fig4a", "fig4b", "fig5"):
        assert (out / f"{name}_response.csv").exists()
    assert not list(out.glob(".*tmp*"))  # nothing half-written left
    assert "Table 1" in text and "52.130633" in text.replace("52.1306332", "52.130633")
    assert "all: 9 items" in text


def test_family_csv_reads_back(out_all):
    _, out, _ = out_all
    meta, cols = rpam.read_csv(out / "fig4b.csv")
    assert meta["varied"] == "h" and len(meta["commands"]) == 7
    assert set(np.unique(cols["h"])) == {0.5, 1.0, 1.5, 2.0, 3.0, 5.0, 10.0}
    assert meta["method"] == "euler" and meta["dt_s"] == 2e-05


def _responses(out, name):
    meta, cols = rpam.read_csv(out / f"{name}_response.csv")
    return cols


def test_fig2b_claims(out_all):
    import csv

    _, out, _ = out_all
    rows = [r for r in csv.DictReader(l for l in open(out / "fig2b_response.csv") if not l.startswith("#"))]
    state = {float(r["phi"]): r["state"] for r in rows}
    mean = {float(r["phi"]): float(r["mean_i_deg"]) for r in rows}
    assert all(state[p] == "locked" for p in state if p <= 20)  # "stable delayed"
    assert all(state[p] == "slipping" for p in state if p >= 30)  # "very delayed"
    assert all(mean[p] < -90 for p in state if p <= 20) and mean[1.0] > -92


def test_fig4b_claims(out_all):
    import csv

    _, out, _ = out_all
    rows = [r for r in csv.DictReader(l for l in open(out / "fig4b_response.csv") if not l.startswith("#"))]
    state = {float(r["h"]): r["state"] for r in rows}
    mean = [float(r["mean_i_deg"]) for r in rows if float(r["h"]) >= 1.5]
    assert state[0.5] == state[1.0] == "slipping"
    assert all(state[h] == "locked" for h in state if h >= 1.5)
    assert all(-45 < m < 0 for m in mean) and np.all(np.diff(mean) > 0)


def test_fig6_grid_file(out_all):
    _, out, _ = out_all
    meta, cols = rpam.read_csv(out / "fig6.csv")
    phi, it, h = cols["phi_deg"], cols["i_target_deg"], cols["h"]
    assert np.unique(phi).size == 31 and np.unique(it).size == 6
    for target in np.unique(it):
        sel = it == target
        assert np.all(np.isfinite(h[sel])) and np.all(np.diff(h[sel]) > 0)


def test_reproduce_unknown_item():
    with pytest.raises(rpam.ParameterError, match="item"):
        rpam.reproduce("fig7", "/tmp")


def test_every_preset_points_to_its_reproduction_section():
    from pathlib import Path

    text = (Path(__file__).resolve().parents[3] / "REPRODUCTION.md").read_text(encoding="utf-8")
    assert set(rpam.PRESETS) == set(ITEMS)
    for name, p in rpam.PRESETS.items():
        doc, anchor = p["reproduction"].split("#")
        assert doc == "REPRODUCTION.md" and f'<a id="{anchor}"></a>' in text
        assert "![" in text and f"docs/figures/{name}.png" in text
