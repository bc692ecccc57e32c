"""The rpam command line: CSV output, acceptance commands, errors and exit codes."""

import os
import subprocess
import sys

import numpy as np
import pytest

import rpam
from rpam._cli.main import main


def run(*args, **kw):
    return subprocess.run([sys.executable, "-m", "rpam", *args], capture_output=True, text=True, **kw)


def test_acceptance_table1_command():
    p = run("solve", "double-shearing", "--phi", "35", "--theta0", "45", "--A", "0.06283185307179587",
            "--omega", "0.3141592653589793", "--t-end", "3", "--method", "euler", "--dt", "2e-5")
    assert p.returncode == 0, p.stderr
    meta, cols = rpam.read_csv(p.stdout)
    assert abs(cols["theta_T_deg"][-1] - 52.130523) < 5e-6
    assert meta["method"] == "euler" and meta["dt_s"] == 2e-5


def test_acceptance_bad_phi_exits_2_with_one_line():
    p = run("solve", "double-shearing", "--phi", "-5")
    assert p.returncode == 2 and p.stdout == ""
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "phi" in lines[0] and "1e-06 <= phi <= 90" in lines[0]


@pytest.mark.parametrize("args,name", [
    (["--phi", "nan"], "phi"),
    (["--phi", "35", "--h", "2"], "h"),
    (["--phi", "35", "--A", "0"], "A"),
    (["--phi", "35", "--omega", "1e9"], "omega"),
    (["--phi", "35", "--t-end", "-1"], "t_end"),
    (["--phi", "35", "--n-points", "1"], "n_points"),
    (["--phi", "35", "--method", "euler"], "dt"),
    (["--phi", "35", "--method", "euler", "--dt", "0.3"], "dt"),
    (["--phi", "35", "--theta0", "inf"], "theta0"),
    (["--phi", "35", "--flow", "simple-shear"], "gamma_dot"),
    (["--phi", "abc"], "phi"),  # argparse: not a number
    (["--phi", "35", "--n-points", "2.5"], "n-points"),
])
def test_cli_validation_errors(args, name, capsys):
    try:
        code = main(["solve", "double-shearing", *args])
    except SystemExit as exc:  # argparse's own type errors
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and name in err[0] and err[0].startswith("rpam: error:")


def test_unknown_model_and_version_and_help():
    p = run("solve", "spencer", "--phi", "35")
    assert p.returncode == 2 and "invalid choice" in p.stderr and len(p.stderr.strip().splitlines()) == 1
    assert run("--version").stdout.strip() == f"rpam {rpam.__version__}"
    h = " ".join(run("solve", "--help").stdout.split())
    for text in ("[deg]", "[1/s]", "[rad/s]", "[s]", "default: 45", "0.04*pi", "0.1*pi", "euler"):
        assert text in h


def test_output_file_equals_stdout_and_regenerates_from_its_command(tmp_path):
    out = tmp_path / "r.csv"
    p = run("solve", "revised-double-shearing", "--phi", "35", "--h", "2", "--n-points", "101",
            "-o", str(out))
    assert p.returncode == 0 and p.stdout == ""
    text = out.read_text()
    assert text == rpam.solve("revised-double-shearing", phi=35, h=2, n_points=101).to_csv()
    meta, _ = rpam.read_csv(text)
    cmd = meta["commands"][0].split()
    assert cmd[:2] == ["rpam", "solve"]
    again = run(*cmd[1:])
    assert again.stdout == text
    assert [f for f in os.listdir(tmp_path)] == ["r.csv"]  # no temporary left behind


def test_simple_shear_and_band_and_cosserat_notes(tmp_path):
    p = run("solve", "double-shearing", "--flow", "simple-shear", "--gamma-dot", "1", "--phi", "30",
            "--t-end", "40")
    assert p.returncode == 0
    _, cols = rpam.read_csv(p.stdout)
    assert cols["theta_T_deg"][-1] == pytest.approx(-60.0, abs=1e-6)
    p = run("solve", "cosserat", "--phi", "35")
    assert p.returncode == 0 and "no real solution" in p.stderr
    _, cols = rpam.read_csv(p.stdout)
    assert np.ma.getmaskarray(cols["theta_T_deg"]).sum() == 653
    p = run("solve", "free-rotating", "--phi", "35")
    _, cols = rpam.read_csv(p.stdout)
    np.testing.assert_allclose(cols["theta_T_upper_deg"] - cols["theta_T_lower_deg"], 35.0)


def test_unwritable_output_gives_one_line_and_leaves_nothing(tmp_path):
    target = tmp_path / "no" / "such" / "dir" / "x.csv"
    p = run("solve", "coaxial", "-o", str(target))
    assert p.returncode == 74 and len(p.stderr.strip().splitlines()) == 1 and "cannot write" in p.stderr
    p = run("solve", "coaxial", "-o", str(tmp_path))  # a folder
    assert p.returncode == 74 and "cannot write" in p.stderr
    assert os.listdir(tmp_path) == []


def test_broken_pipe_is_quiet():
    p = subprocess.run(f"'{sys.executable}' -m rpam solve double-shearing --phi 35 --n-points 200001 | head -1",
                       shell=True, capture_output=True, text=True)
    assert p.stdout.startswith("# rpam: ") and "Traceback" not in p.stderr and p.stderr == ""


def test_full_disk_leaves_no_file_under_the_name(tmp_path, monkeypatch, capsys):
    import errno

    def full(fd):  # the write error a full disk gives when the data reach it
        raise OSError(errno.ENOSPC, "No space left on device")

    target = tmp_path / "out.csv"
    target.write_text("a user's earlier file\n")
    monkeypatch.setattr(os, "fsync", full)
    code = main(["solve", "coaxial", "-o", str(target)])
    monkeypatch.undo()
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 74 and len(err) == 1 and "No space left on device" in err[0]
    assert target.read_text() == "a user's earlier file\n"  # nothing a user made is lost
    assert os.listdir(tmp_path) == ["out.csv"]


def test_interrupt_mid_run_exits_130_and_leaves_nothing(tmp_path, monkeypatch, capsys):
    import rpam._cli.solve as cli_solve

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli_solve, "solve", interrupted)
    code = main(["solve", "coaxial", "-o", str(tmp_path / "x.csv")])
    assert code == 130 and capsys.readouterr().err.strip() == "rpam: interrupted"
    assert os.listdir(tmp_path) == []


def test_real_full_disk_on_a_tiny_tmpfs(tmp_path):
    mnt = tmp_path / "tiny"
    mnt.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mnt)],
                                           capture_output=True).returncode:
        pytest.skip("needs root and a mountable tmpfs; the injected-error test covers the path")
    try:
        p = run("solve", "double-shearing", "--phi", "35", "-o", str(mnt / "x.csv"))
        assert p.returncode == 74
        assert p.stderr.strip() == f"rpam: error: cannot write '{mnt / 'x.csv'}': No space left on device"
        assert os.listdir(mnt) == []
    finally:
        subprocess.run(["umount", str(mnt)], check=False)
