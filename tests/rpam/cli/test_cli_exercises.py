"""``rpam exercises``: the teacher's sheets (one page per roster row with its link and a QR code
that decodes to it), the answer key against rpam, and the refusals of a bad roster."""

import csv
import html
import io
import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import rpam
from rpam._cli.main import main

zxingcpp = pytest.importorskip("zxingcpp", reason="the QR decoder of the tests (pip install zxing-cpp)")

ROOT = Path(__file__).resolve().parents[3]
EXAMPLE = ROOT / "docs" / "examples" / "roster.csv"
BASE = "https://rpam.example.org/explorer"
ROSTER = ("student_id,name,email\n"
          "s01,Ada Lovelace,ada@example.org\n"
          "b.smith,<script>alert('x')</script> & \"Bob\",b@example.org\n"
          "j_doe-7,\"Doe, Jane\",\n"
          "Z9,Émilie du Châtelet,\n")
IDS = ["s01", "b.smith", "j_doe-7", "Z9"]


def _roster(tmp_path, text=ROSTER, name="roster.csv"):
    p = tmp_path / name
    p.write_bytes(text.encode("utf-8") if isinstance(text, str) else text)
    return p


def _sheets(tmp_path, name="lock-phi", roster=None, *extra):
    out = tmp_path / "out"
    code = main(["exercises", name, "--roster", str(roster or _roster(tmp_path)), "--out", str(out),
                 "--base-url", BASE, *extra])
    assert code == 0
    return out


def qr_matrix(svg):
    """The modules of segno's inline SVG (a viewBox, one path of 'M x y' / 'm dx dy' moves and
    'h n' runs, maybe scaled), read back as a 0/1 matrix."""
    w = float(re.search(r'viewBox="0 0 ([\d.]+) [\d.]+"', svg).group(1))
    sc = re.search(r'scale\(([\d.]+)\)', svg)
    scale = float(sc.group(1)) if sc else 1.0
    d = re.search(r' d="([^"]+)"', svg).group(1)
    n = int(round(w / scale))
    m = np.zeros((n, n), dtype=np.uint8)
    x = y = 0.0
    for cmd, a, b in re.findall(r"([MmHh])(-?[\d.]+)(?:\s+(-?[\d.]+))?", d):
        a = float(a)
        if cmd == "M":
            x, y = a, float(b)
        elif cmd == "m":
            x, y = x + a, y + float(b)
        else:  # a dark run of a modules on the row y - 0.5 (the stroke is centred on the row)
            x2 = x + a if cmd == "h" else a
            m[int(math.floor(y)), int(round(x)):int(round(x2))] = 1
            x = x2
    return m


def decode_svg(svg):
    """The text of the QR code drawn by ``svg`` (zxing-cpp on a rendering of its modules)."""
    m = qr_matrix(svg)
    img = np.kron(1 - m, np.ones((6, 6), dtype=np.uint8)) * 255
    found = zxingcpp.read_barcodes(np.ascontiguousarray(img.astype(np.uint8)))
    assert len(found) == 1
    return found[0].text


def _link(name, sid):
    return f"{BASE}/?exercise={name}&student={sid}"


# --- the sheets ---------------------------------------------------------------------------------------
def test_one_page_per_student_with_its_link_and_a_qr_code_that_decodes_to_it(tmp_path, capsys):
    out = _sheets(tmp_path)
    pages = sorted((out / "students").iterdir())
    assert [p.stem for p in pages] == sorted(IDS)
    for sid in IDS:
        text = (out / "students" / f"{sid}.html").read_text("utf-8")
        link = _link("lock-phi", sid)
        assert f'href="{html.escape(link)}"' in text and f">{html.escape(link)}<" in text
        svgs = re.findall(r"<svg.*?</svg>", text, flags=re.S)
        assert len(svgs) == 1 and decode_svg(svgs[0]) == link
        v = rpam.get_exercise("lock-phi").variant(sid)
        assert html.escape(v.question) in text
        assert "http" not in text.replace(link, "").replace(html.escape(link), ""), "no other address"
        assert "<script" not in text and "src=" not in text, "no script, nothing fetched"
    assert capsys.readouterr().out.startswith("lock-phi: 4 student pages, all.html and key.csv in ")


def test_all_html_holds_every_page_in_roster_order_with_page_breaks(tmp_path):
    out = _sheets(tmp_path)
    text = (out / "all.html").read_text("utf-8")
    found = re.findall(r'<div class="student" data-student="([^"]+)"', text)
    assert found == IDS
    assert "break-before: page" in text
    svgs = re.findall(r"<svg.*?</svg>", text, flags=re.S)
    assert [decode_svg(s) for s in svgs] == [_link("lock-phi", s) for s in IDS]


def test_roster_values_are_escaped(tmp_path):
    out = _sheets(tmp_path)
    text = (out / "students" / "b.smith.html").read_text("utf-8")
    assert "<script>" not in text and "alert(" in text
    assert html.escape("<script>alert('x')</script> & \"Bob\"") in text
    assert "Doe, Jane" in (out / "students" / "j_doe-7.html").read_text("utf-8")
    assert "Émilie du Châtelet" in (out / "all.html").read_text("utf-8")
    assert "ada@example.org" not in (out / "all.html").read_text("utf-8"), "other columns stay out"


def test_the_key_against_rpam(tmp_path):
    out = _sheets(tmp_path)
    rows = list(csv.DictReader(io.StringIO((out / "key.csv").read_text("utf-8"))))
    assert list(rows[0]) == ["exercise", "student_id", "b", "answer", "unit", "tolerance"]
    assert [r["student_id"] for r in rows] == IDS
    for r in rows:
        b = float(r["b"])
        assert float(r["answer"]) == math.degrees(math.asin(b / rpam.lock_boundary(b)))
        assert r["unit"] == "deg" and float(r["tolerance"]) == 0.1
        assert rpam.get_exercise("lock-phi").variant(r["student_id"]).values["b"] == b


def test_all_exercises_key_records_and_pages(tmp_path):
    out = _sheets(tmp_path, "all")
    rows = list(csv.DictReader(io.StringIO((out / "key.csv").read_text("utf-8"))))
    assert len(rows) == len(IDS) * len(rpam.EXERCISES)
    for r in rows:
        v = rpam.get_exercise(r["exercise"]).variant(r["student_id"])
        for q, val in v.values.items():
            assert r[q] == (val if isinstance(val, str) else repr(val))
        assert r["answer"] == (v.answer if isinstance(v.answer, str) else repr(v.answer))
        assert r["unit"] == v.unit and r["tolerance"] == ("" if v.tolerance is None else repr(v.tolerance))
    page = (out / "students" / "s01.html").read_text("utf-8")
    svgs = re.findall(r"<svg.*?</svg>", page, flags=re.S)
    assert [decode_svg(s) for s in svgs] == [_link(n, "s01") for n in rpam.EXERCISES]
    # the record exercise's data files: rpam reads them and compare ranks the generating model first
    for sid in IDS:
        rec = out / "records" / f"which-model-{sid}.csv"
        v = rpam.get_exercise("which-model").variant(sid)
        assert rec.read_text("utf-8") == v.record_csv()
        assert rpam.compare(rpam.read_measured(rec)).fits[0].model == v.answer
    assert f"records/which-model-s01.csv" in page


def test_the_example_roster_works(tmp_path):
    out = _sheets(tmp_path, "calibrate-h", EXAMPLE)
    with open(EXAMPLE, encoding="utf-8") as fh:
        n = sum(1 for _ in csv.DictReader(fh))
    assert len(list((out / "students").iterdir())) == n >= 3


def test_a_teachers_own_file_and_the_list(tmp_path, capsys):
    own = tmp_path / "mine.toml"
    own.write_text('[my-lock]\ntitle = "Locking"\ncomputation = "lock_phi"\n'
                   'question = "With b = {b:.2f}, below which φ does Spencer\'s model lock?"\n'
                   'unit = "deg"\ntolerance = 0.25\nhints = ["Use the lock map."]\n'
                   'vary.b = { min = 0.5, max = 0.9, step = 0.05 }\n', "utf-8")
    assert main(["exercises", "--list", "--file", str(own)]) == 0
    listed = capsys.readouterr().out.splitlines()
    assert listed[-1] == "my-lock: Locking" and len(listed) == len(rpam.EXERCISES) + 1
    out = _sheets(tmp_path, "my-lock", None, "--file", str(own))
    # the sheets' links open only in an explorer that serves the same file: said, with the command
    assert f"rpam explore --exercises {own}" in capsys.readouterr().out.splitlines()[-1]
    assert decode_svg(re.search(r"<svg.*?</svg>", (out / "students" / "s01.html").read_text("utf-8"),
                                flags=re.S).group(0)) == _link("my-lock", "s01")
    own.write_text('[lock-phi]\ntitle = "x"\n', "utf-8")
    assert main(["exercises", "lock-phi", "--file", str(own), "--roster", "r", "--out", "o"]) == 2
    assert "exercise" in capsys.readouterr().err


def test_the_qr_code_is_what_a_browser_draws(tmp_path):
    """Chromium prints the page to an image; zxing-cpp finds the student's link in it."""
    chromium = shutil.which("chromium")
    if chromium is None:
        pytest.skip("Debian's chromium is not installed (tests/run.sh installs it)")
    from PIL import Image

    out = _sheets(tmp_path)
    png = tmp_path / "page.png"
    subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu", f"--screenshot={png}",
                    "--window-size=900,900", (out / "students" / "j_doe-7.html").as_uri()],
                   capture_output=True, timeout=120, check=False)
    if not png.exists():
        pytest.skip("chromium could not take a screenshot here")
    img = np.asarray(Image.open(png).convert("L"))
    assert [b.text for b in zxingcpp.read_barcodes(img)] == [_link("lock-phi", "j_doe-7")]


# --- a bad roster: one line naming its row, exit 2, nothing written --------------------------------------
@pytest.mark.parametrize("text,says", [
    ("name,email\nAda,a@x\n", "student_id column"),
    ("student_id,name\ns01,Ada\n,Bob\n", "row 2 (line 3): student_id is empty"),
    ("student_id,name\ns01,Ada\ns02,Bob\nS01,Cy\n", "row 3 (line 4): 'S01' is also row 1"),
    ("student_id,name\ns01,Ada\na b,Bob\n", "row 2 (line 3): student_id = 'a b'"),
    ("student_id,name\nx/../y,Ada\n", "row 1 (line 2): student_id = 'x/../y'"),
    ("student_id,name\ns01,Ada\nst?x=1,Bob\n", "row 2 (line 3)"),
    ("student_id,name\ns01,Ada\nélève,Bob\n", "row 2 (line 3)"),
    ("student_id,name\ns01,Ada,extra\n", "row 1 (line 2) has 3"),
    ("", "empty"),
    ("student_id,name\n", "no row"),
    ("student_id\n" + "x" * 65 + "\n", "row 1 (line 2)"),
    (b"student_id\ns01\n\xff\xfe\n", "UTF-8"),
    ("student_id,name\n\ns01,Ada\n\n\"s02,Bob\n", "row 2"),
])
def test_a_bad_roster_is_one_line_naming_its_row(tmp_path, capsys, text, says):
    roster = _roster(tmp_path, text)
    out = tmp_path / "out"
    assert main(["exercises", "all", "--roster", str(roster), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("rpam: error: roster = ") and says in err[0], err
    assert not out.exists()


def test_an_unreadable_roster(tmp_path, capsys):
    out = tmp_path / "out"
    for roster in (tmp_path / "missing.csv", tmp_path):
        assert main(["exercises", "lock-phi", "--roster", str(roster), "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "roster" in err[0] and "readable" in err[0]
    assert not out.exists()


@pytest.mark.parametrize("url", ["ftp://x.org", "localhost:5006", "https://x.org/?a=1", "https://x.org/#f",
                                 "https://x.org/\"><script>", "", "https:///path"])
def test_a_bad_base_url_writes_nothing(tmp_path, capsys, url):
    out = tmp_path / "out"
    assert main(["exercises", "lock-phi", "--roster", str(_roster(tmp_path)), "--out", str(out),
                 "--base-url", url]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "base_url" in err[0]
    assert not out.exists()


def test_unknown_exercise_and_missing_options(tmp_path, capsys):
    r = str(_roster(tmp_path))
    assert main(["exercises", "nope", "--roster", r, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "lock-phi" in err and "all" in err and len(err.strip().splitlines()) == 1
    assert main(["exercises", "lock-phi", "--out", str(tmp_path / "o")]) == 2
    assert "--roster" in capsys.readouterr().err
    assert main(["exercises", "--roster", r, "--out", str(tmp_path / "o")]) == 2
    assert "NAME" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_failed_write_leaves_no_file_under_its_name(tmp_path, monkeypatch, capsys):
    import rpam._solving.result as R

    real = R.write_atomic
    calls = []

    def flaky(path, write, **kw):
        calls.append(path)
        if str(path).endswith("key.csv"):
            raise OSError(28, "No space left on device", path)
        return real(path, write, **kw)

    monkeypatch.setattr(R, "write_atomic", flaky)
    out = tmp_path / "out"
    assert main(["exercises", "lock-phi", "--roster", str(_roster(tmp_path)), "--out", str(out)]) == 74
    assert "key.csv" in capsys.readouterr().err
    assert not (out / "key.csv").exists()
    assert not [p for p in out.rglob(".*tmp*")], "no temporary left"
