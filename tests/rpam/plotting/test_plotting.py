"""The PNG writer of the static figures (rpam._plotting.figures.save_png, used by the lock map,
the fit, the reproduction and the CLI): written through write_atomic, so the bytes are fsynced
before the rename, and a failed write names the user's path, never a temporary file, and
leaves nothing behind."""

import errno
import os

import pytest

pytest.importorskip("matplotlib")

import rpam  # noqa: E402
from rpam._cli.main import main  # noqa: E402
from rpam._plotting.figures import _figure, save_png  # noqa: E402
from rpam._plotting.lockmap import plot_lock_map  # noqa: E402


def _small_figure():
    fig, ax = _figure((2.0, 1.5))
    ax.plot([0, 1], [1, 0])
    return fig


def test_save_png_writes_the_png_and_fsyncs_it(tmp_path, monkeypatch):
    synced = []
    real_fsync = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: (synced.append(fd), real_fsync(fd)))
    out = save_png(_small_figure(), tmp_path / "a.png")
    assert out == str(tmp_path / "a.png")
    assert (tmp_path / "a.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(synced) == 1 and os.listdir(tmp_path) == ["a.png"]


def test_a_write_that_fails_midway_names_the_path_and_leaves_nothing(tmp_path):
    fig = _small_figure()

    def savefig(fh, **kw):
        fh.write(b"\x89PNG partial")
        raise OSError(errno.ENOSPC, "No space left on device", "/somewhere/.tmp")

    fig.savefig = savefig
    target = tmp_path / "full.png"
    with pytest.raises(OSError) as err:
        save_png(fig, target)
    assert err.value.filename == str(target) and err.value.errno == errno.ENOSPC
    assert ".tmp" not in str(err.value)
    assert os.listdir(tmp_path) == []


def test_a_target_that_cannot_be_replaced_names_the_path_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "taken.png"
    target.mkdir()  # a folder under the name: the rename fails
    with pytest.raises(OSError) as err:
        save_png(_small_figure(), target)
    assert err.value.filename == str(target)
    assert os.listdir(tmp_path) == ["taken.png"] and target.is_dir() and not os.listdir(target)


def test_an_existing_png_is_kept_whole_when_the_new_one_fails(tmp_path):
    target = tmp_path / "old.png"
    save_png(_small_figure(), target)
    before = target.read_bytes()
    fig = _small_figure()

    def savefig(fh, **kw):
        raise OSError(errno.EIO, "Input/output error")

    fig.savefig = savefig
    with pytest.raises(OSError):
        save_png(fig, target)
    assert target.read_bytes() == before and os.listdir(tmp_path) == ["old.png"]


def test_cli_png_error_names_the_users_path(tmp_path, capsys):
    target = tmp_path / "map.png"
    target.mkdir()
    status = main(["lockmap", "--n", "5", "--png", str(target), "--output", str(tmp_path / "m.csv")])
    err = capsys.readouterr().err.strip().splitlines()
    assert status != 0 and len(err) == 1
    assert repr(str(target)) in err[0] and ".tmp" not in err[0]
    assert sorted(os.listdir(tmp_path)) in (["map.png"], ["m.csv", "map.png"])


def test_plot_lock_map_draws_through_the_shared_figure(tmp_path):
    fig = plot_lock_map(rpam.lock_map((-2.0, 2.0), (0.0, 1.0), n=(11, 4)))
    assert tuple(fig.get_size_inches()) == (7.0, 4.8) and len(fig.axes) == 2  # the map, its colorbar
