"""rpam animate: the GIF and PNG frames of the soil element, their flags, and atomic writing."""

import errno
import os
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("matplotlib")
Image = pytest.importorskip("PIL.Image")

import rpam  # noqa: E402
import rpam._plotting.animate as A  # noqa: E402
from rpam._plotting.animate import animate, frame_times, render_frame  # noqa: E402
from rpam._cli.main import main  # noqa: E402
from rpam._analysis.element import axis_segments, element_frames  # noqa: E402

SMALL = ["--frames", "6", "--size", "400x240"]
SIZE = (400, 240)


def gif_frames(path):
    im = Image.open(path)
    out = []
    for k in range(im.n_frames):
        im.seek(k)
        out.append(np.asarray(im.convert("RGB")))
    return im, out


def one_error_line(capsys):
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert captured.out == "" and len(lines) == 1 and lines[0].startswith("rpam: error:"), captured.err
    return lines[0]


@pytest.mark.parametrize("extra", [[], ["--n-points", "6"]])
def test_gif_has_the_frames_asked_for_and_successive_frames_differ(tmp_path, capsys, extra):
    out = tmp_path / "a.gif"
    assert main(["animate", "double-shearing", "--phi", "35", *SMALL, *extra, "--out", str(out)]) == 0
    assert capsys.readouterr().out == ""
    im, frames = gif_frames(out)
    assert im.n_frames == 6 and im.size == SIZE and im.info["duration"] == 50 and im.info["loop"] == 0
    for a, b in zip(frames, frames[1:]):
        assert not np.array_equal(a, b)
    assert os.listdir(tmp_path) == ["a.gif"]  # no temporary left behind


def test_gif_frames_are_the_frames_render_frame_draws(tmp_path):
    """Frame k of the GIF is render_frame at frame_times[k], up to the GIF's 256 colours."""
    r = rpam.solve("revised-double-shearing", phi=35, h=2, t_end=10, n_points=501)
    out = tmp_path / "r.gif"
    animate(r, out, frames=4, size=SIZE, fps=10)
    im, frames = gif_frames(out)
    assert im.n_frames == 4 and im.info["duration"] == 100
    for k, t in enumerate(frame_times(r, 4)):
        want = render_frame(r, t, size=SIZE).astype(int)
        assert np.abs(frames[k].astype(int) - want).mean() < 0.5


@pytest.mark.parametrize("model,args", [
    ("double-shearing", ["--phi", "35"]),
    ("free-rotating", ["--phi", "35"]),
    ("cosserat", ["--phi", "35"]),  # theta_T masked around t = 7.5: no stress cross
    ("coaxial", ["--flow", "simple-shear", "--gamma-dot", "0.5"]),  # theta_D fixed: theta_T over t
])
def test_png_at_t_is_render_frame_pixel_for_pixel(tmp_path, model, args):
    out = tmp_path / "f.png"
    assert main(["animate", model, *args, "--size", "400x240", "--out", str(out), "--t", "7.5"]) == 0
    png = np.asarray(Image.open(out).convert("RGB"))
    kw = dict(phi=35.0) if "--phi" in args else dict(flow="simple-shear", gamma_dot=0.5)
    frame = render_frame(model, 7.5, size="400x240", **kw)
    assert frame.shape == (240, 400, 3) and frame.dtype == np.uint8
    np.testing.assert_array_equal(png, frame)
    assert os.listdir(tmp_path) == ["f.png"]


def test_the_same_frame_from_a_name_a_result_and_a_mapping():
    r = rpam.solve("double-shearing", phi=30, t_end=6, n_points=301)
    a = render_frame("double-shearing", 2.0, size=SIZE, phi=30, t_end=6, n_points=301)
    np.testing.assert_array_equal(a, render_frame(r, 2.0, size=SIZE))
    np.testing.assert_array_equal(a, render_frame({"double-shearing": r}, 2.0, size=SIZE))
    both = render_frame({"double-shearing": r,
                         "free-rotating": rpam.solve("free-rotating", phi=30, t_end=6, n_points=301)},
                        2.0, size=SIZE)
    assert both.shape == a.shape and not np.array_equal(both, a)
    with pytest.raises(rpam.ParameterError, match="results"):
        render_frame({"a": r, "b": rpam.solve("coaxial", t_end=6, n_points=101)}, 1.0, size=SIZE)
    with pytest.raises(rpam.ParameterError, match="phi"):
        render_frame(r, 1.0, size=SIZE, phi=20)  # solve settings only with a model name


def test_the_drawing_places_rpam_numbers():
    """The artists of a frame hold the numbers of element_frames and the result, unchanged."""
    r = rpam.solve("double-shearing", phi=35, t_end=8, n_points=401)
    results = {"double-shearing": r}
    scene = A._Scene(results, SIZE)
    fr = element_frames(results, [3.0, 6.0], phi=35.0)
    scene.draw(fr, 1)
    np.testing.assert_array_equal(scene.square.get_xy()[:5],
                                  np.column_stack([fr.square_x[1], fr.square_y[1]]))
    x0, y0, x1, y1 = axis_segments(fr.theta_D[1], scene.cross_len["D"])
    np.testing.assert_array_equal(scene.d_major.get_data(), ([x0, x1], [y0, y1]))
    st = rpam.stress_state(fr.theta_T["double-shearing"][1], 35.0)
    x0, y0, x1, y1 = axis_segments(st.theta_3, scene.cross_len["T"])
    np.testing.assert_array_equal(scene.t_lines["double-shearing"][0].get_data(), ([x0, x1], [y0, y1]))
    mc = fr.stress["double-shearing"]
    pole = scene.s_art["double-shearing"][2].get_data()
    assert (pole[0][0], pole[1][0]) == (mc.pole_normal[1], mc.pole_shear[1])
    assert tuple(np.ravel(scene.r_pole.get_data())) == (fr.rate.pole_normal[1], fr.rate.pole_shear[1])
    k = int(np.searchsorted(r.t, 6.0))
    title = scene.title.get_text()
    assert f"t = {r.t[k]:.2f} s" in title and f"θ_D = {r.theta_D[k]:.1f}°" in title
    assert f"θ_T = {r.theta_T[k]:.1f}°" in title and f"i = {r.i[k]:.1f}°" in title
    scene.close()


def layout_boxes(scene):
    """The boxes [px] of the frame last drawn, from the figure itself: its texts (the header)
    and legends, every axes' non-empty titles ({name: Bbox}); and per axes its plotting
    area, x-axis and y-axis (ticks' labels and axis label) ({axes index: {part: Bbox}})."""
    fig = scene.fig
    r = fig.canvas.get_renderer()
    texts = {f"figure text {k}": t.get_window_extent(r) for k, t in enumerate(fig.texts)}
    texts.update({f"legend {k}": lg.get_window_extent(r) for k, lg in enumerate(fig.legends)})
    parts = {}
    for k, ax in enumerate(fig.axes):
        for loc, t in (("centre", ax.title), ("left", ax._left_title), ("right", ax._right_title)):
            if t.get_text():
                texts[f"axes {k} {loc} title"] = t.get_window_extent(r)
        parts[k] = {"area": ax.bbox.frozen(), "x-axis": ax.xaxis.get_tightbbox(r),
                    "y-axis": ax.yaxis.get_tightbbox(r)}
    return texts, parts


def _overlap(a, b):
    """The area [px^2] two boxes share (0 when they only touch or are apart)."""
    return max(min(a.x1, b.x1) - max(a.x0, b.x0), 0.0) * max(min(a.y1, b.y1) - max(a.y0, b.y0), 0.0)


ALL_MODELS = ["double-shearing", "revised-double-shearing", "cosserat", "coaxial", "free-rotating"]
FOUR = ["double-shearing", "cosserat", "coaxial", "free-rotating"]


@pytest.mark.parametrize("size,models", [
    ((1200, 600), FOUR), ((1200, 600), ALL_MODELS), ((1200, 600), ["double-shearing"]),
    ((1000, 500), FOUR), ((1000, 500), ALL_MODELS), ((800, 600), ALL_MODELS),
    ((1600, 600), ["cosserat", "free-rotating"]), ((2400, 800), ALL_MODELS),
])
def test_no_text_overlaps_another_text_or_a_panel(size, models):
    """The header, the legend and every title (the element's, one line per model) share no
    pixel with one another nor with any panel's plotting area or axis labels, panels' labels
    none with another panel's, and all of them lie in the figure, in every frame drawn."""
    results = {m: rpam.solve(m, phi=35, **(dict(h=2) if m == "revised-double-shearing" else {}))
               for m in models}
    w, h = size
    scene = A._Scene(results, size)
    # t = 7.5: cosserat has no real theta_T; t = 10: the band's widest line
    fr = element_frames(results, [0.0, 5.0, 7.5, 10.0, 15.0, 20.0], phi=scene.phi, extent=A._EXTENT)
    try:
        for k in range(len(fr)):
            scene.draw(fr, k)
            texts, parts = layout_boxes(scene)
            assert len(texts) == 2 + 4  # header, legend, the four panels' titles
            header = texts["figure text 0"]
            assert header.height > 0.8 * len(models) * scene.fig.texts[0].get_fontsize() * A._DPI / 72
            element = scene.title.get_window_extent(scene.canvas.get_renderer())
            assert element.height > 0.8 * (1 + len(models)) * scene.title.get_fontsize() * A._DPI / 72
            pieces = dict(texts)
            pieces.update({f"axes {k} {p}": b for k, ps in parts.items() for p, b in ps.items()})
            for name, b in pieces.items():
                assert 0 <= b.x0 < b.x1 <= w and 0 <= b.y0 < b.y1 <= h, (name, b.extents, size)
            names = sorted(pieces)
            for i, a in enumerate(names):
                for b in names[i + 1:]:
                    same_axes = a.split()[:2] == b.split()[:2] and a.startswith("axes ")
                    if a in texts or b in texts or not same_axes:
                        assert _overlap(pieces[a], pieces[b]) == 0.0, (
                            a, pieces[a].extents, b, pieces[b].extents, size, fr.t[k])
    finally:
        scene.close()


@pytest.mark.parametrize("args,name,allowed", [
    (["--fps", "0"], "fps", "1 <= fps <= 60"),
    (["--fps", "61"], "fps", "1 <= fps <= 60"),
    (["--fps", "fast"], "fps", "1 <= fps <= 60"),
    (["--frames", "1"], "frames", "2 <= frames <= 600"),
    (["--frames", "601"], "frames", "2 <= frames <= 600"),
    (["--frames", "2.5"], "frames", "2 <= frames <= 600"),
    (["--frames", "50", "--n-points", "20"], "frames", "2 <= frames <= 20"),
    (["--size", "199x300"], "size", "200 <= W <= 2400"),
    (["--size", "2400x1700"], "size", "W*H <= 3840000"),
    (["--size", "1200"], "size", "WxH"),
    (["--out", "anim.mp4"], "out", ".gif"),
    (["--out", "anim.gif", "--t", "3"], "t", ".png"),
    (["--out", "frame.png", "--t", "20.5"], "t", "0 <= t <= 20"),
    (["--out", "frame.png", "--t", "-1"], "t", "0 <= t <= 20"),
    (["--out", "frame.png", "--t", "soon"], "t", "0 <= t <= t_end"),
    (["--phi", "-5"], "phi", "1e-06 <= phi <= 90"),
    (["--theta0", "nan"], "theta0", "finite"),
])
def test_bad_flags_exit_2_with_one_line_and_write_nothing(tmp_path, monkeypatch, capsys, args, name, allowed):
    monkeypatch.chdir(tmp_path)
    argv = ["animate", "double-shearing", "--phi", "35", *args] if args[0] != "--phi" else \
        ["animate", "double-shearing", *args]
    assert main(argv) == 2
    line = one_error_line(capsys)
    assert f"{name} = " in line and allowed in line
    value = args[args.index("--" + name) + 1] if "--" + name in args else None
    if value is not None:
        assert value.replace("-", "") in line.replace("-", "")
    assert os.listdir(tmp_path) == []


def test_python_api_refuses_bad_values():
    r = rpam.solve("coaxial", t_end=4, n_points=101)
    for kw, name in [(dict(fps=0.5), "fps"), (dict(frames=True), "frames"), (dict(size=(200, 100)), "size"),
                     (dict(size=(300.0, 300)), "size"), (dict(t=1.0), "t")]:
        with pytest.raises(rpam.ParameterError) as e:
            animate(r, "x.gif", **kw)
        assert e.value.name == name
    with pytest.raises(rpam.ParameterError, match="t = 5"):
        render_frame(r, 5.0, size=SIZE)
    with pytest.raises(rpam.ParameterError, match="frames"):
        frame_times(r, 102)
    np.testing.assert_array_equal(frame_times(r, 101), r.t)


def _existing(path):
    path.write_bytes(b"a user's earlier file")
    return path


def test_a_failing_gif_writer_leaves_the_earlier_file(tmp_path, monkeypatch, capsys):
    """The disk fills after two frames: exit 74, one line, the earlier file kept, no temporary."""
    from PIL import GifImagePlugin

    target = _existing(tmp_path / "a.gif")
    real, calls = GifImagePlugin.getdata, []

    def fills_up(*a, **k):
        calls.append(1)
        if len(calls) == 3:
            assert any(n.endswith(".tmp.gif") for n in os.listdir(tmp_path))  # a partial temporary
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(*a, **k)

    monkeypatch.setattr(GifImagePlugin, "getdata", fills_up)
    assert main(["animate", "coaxial", *SMALL, "--out", str(target)]) == 74
    line = one_error_line(capsys)
    assert "No space left on device" in line and repr(str(target)) in line
    assert target.read_bytes() == b"a user's earlier file" and os.listdir(tmp_path) == ["a.gif"]


def test_a_failing_png_writer_and_fsync_leave_nothing(tmp_path, monkeypatch, capsys):
    target = tmp_path / "f.png"

    def half_written(self, fp, *a, **k):
        fp.write(b"\x89PNG\r\n")
        raise OSError(errno.EIO, "Input/output error")

    monkeypatch.setattr(Image.Image, "save", half_written)
    assert main(["animate", "coaxial", "--size", "400x240", "--out", str(target), "--t", "1"]) == 74
    assert "Input/output error" in one_error_line(capsys)
    assert os.listdir(tmp_path) == []
    monkeypatch.undo()

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    assert main(["animate", "coaxial", "--size", "400x240", "--out", str(target)]) == 74
    assert "No space left on device" in one_error_line(capsys)
    assert os.listdir(tmp_path) == []


def test_the_default_name_is_not_clobbered_on_failure(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    target = _existing(tmp_path / "anim.gif")
    assert main(["animate", "double-shearing", "--phi", "35", "--fps", "99"]) == 2
    one_error_line(capsys)

    draw, calls = A._Scene.draw, []

    def interrupted(self, fr, k):
        calls.append(k)
        if k == 2:
            raise KeyboardInterrupt
        return draw(self, fr, k)

    monkeypatch.setattr(A._Scene, "draw", interrupted)
    assert main(["animate", "coaxial", *SMALL]) == 130
    assert capsys.readouterr().err.strip() == "rpam: interrupted" and calls == [0, 1, 2]

    def broken(self, fr, k):
        raise RuntimeError("a bug while drawing")

    monkeypatch.setattr(A._Scene, "draw", broken)
    with pytest.raises(RuntimeError):
        animate("coaxial", "anim.gif", frames=3, size=SIZE)
    assert target.read_bytes() == b"a user's earlier file" and os.listdir(tmp_path) == ["anim.gif"]

    monkeypatch.undo()
    monkeypatch.chdir(tmp_path)
    assert main(["animate", "coaxial", "--frames", "3", "--size", "400x240"]) == 0  # now it may
    assert Image.open(target).n_frames == 3 and os.listdir(tmp_path) == ["anim.gif"]


def test_unwritable_folder_exits_74(tmp_path, capsys):
    assert main(["animate", "coaxial", *SMALL, "--out", str(tmp_path / "no" / "such.gif")]) == 74
    assert "cannot write" in one_error_line(capsys)


def test_help_names_units_and_import_rpam_stays_light(capsys):
    with pytest.raises(SystemExit) as e:
        main(["animate", "--help"])
    assert e.value.code == 0
    h = " ".join(capsys.readouterr().out.split())
    for text in ("--fps", "--frames", "--size", "--t T", "--out", "[1/s]", "[px]", "[s]", "[deg]",
                 "default: anim.gif", "--phi", "--gamma-dot", "--method"):
        assert text in h
    code = ("import sys, rpam, rpam._plotting.animate, rpam._cli.main; rpam._cli.main.build_parser(); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('matplotlib', 'PIL')))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 0 and p.stdout.strip() == "[]", p.stderr


def test_animate_reports_its_progress_frame_by_frame(tmp_path):
    seen = []
    out = tmp_path / "p.gif"
    rpam.animate("double-shearing", out, frames=4, size=(300, 200), phi=35.0,
                 progress=lambda k, n: seen.append((k, n)))
    assert seen == [(1, 4), (2, 4), (3, 4), (4, 4)] and out.exists()
