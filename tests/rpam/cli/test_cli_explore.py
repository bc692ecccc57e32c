"""``rpam explore``: it serves through the one serve entry point (rpam_explorer.serving.main,
after its re-exec with glibc's malloc), never imports Panel before it runs, checks its options
with one line, and says in one line how to install the [app] extra when it is missing. The
served command itself, from an installed wheel, is tests/test_wheel.py's."""

import os
import subprocess
import sys

import pytest

from rpam._cli import explore as _cli_explore
from rpam._cli.main import main

SETTINGS = ("RPAM_PORT", "RPAM_ADDRESS", "RPAM_ALLOW_ORIGIN", "RPAM_ALLOW_ANY_ORIGIN", "RPAM_NUM_PROCS",
            "BOKEH_ALLOW_WS_ORIGIN", "RPAM_EXERCISES_FILE")


def run(*args, env=None):
    e = {k: v for k, v in os.environ.items() if k not in SETTINGS}
    return subprocess.run([sys.executable, "-m", "rpam", *args], capture_output=True, text=True,
                          env=dict(e, **(env or {})), timeout=120)


def test_help_lists_explore_and_loads_no_panel():
    code = ("import sys\nfrom rpam._cli.main import main\n"
            "try:\n    main(['explore', '--help'])\nexcept SystemExit as e:\n    assert e.code == 0\n"
            "print(sorted(m for m in ('panel', 'param', 'holoviews', 'bokeh', 'rpam_explorer') if m in sys.modules))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert "--port" in p.stdout and "--address" in p.stdout and "--show" in p.stdout
    assert 'pip install "rpam[app]"' in " ".join(p.stdout.split())  # however argparse wraps it
    assert p.stdout.strip().splitlines()[-1] == "[]"
    assert "explore" in run("--help").stdout


def test_explore_serves_through_the_one_entry_point(monkeypatch):
    pytest.importorskip("panel")
    from rpam_explorer import serving

    calls = []
    monkeypatch.setattr(serving, "exec_with_allocator", lambda: calls.append("exec") or False)
    monkeypatch.setattr(serving, "main", lambda **kw: calls.append(kw) or 0)
    args = ["explore", "--port", "5999", "--address", "0.0.0.0", "--show"]
    monkeypatch.setattr(sys, "argv", ["rpam", *args])  # the program is `rpam explore`
    assert main(args) == 0
    assert calls == ["exec", {"port": 5999, "address": "0.0.0.0", "extra": ["--show"],
                              "prefix": "rpam explore: error"}]
    calls.clear()
    monkeypatch.setattr(sys, "argv", ["rpam", "explore"])
    assert main(["explore"]) == 0  # the environment's settings (RPAM_PORT, ...), as python -m app.serve
    assert calls == ["exec", {"port": None, "address": None, "extra": [], "prefix": "rpam explore: error"}]
    calls.clear()
    monkeypatch.setattr(sys, "argv", ["some_program.py"])  # a program calling rpam's main is not exec'd
    assert main(["explore"]) == 0
    assert calls == [{"port": None, "address": None, "extra": [], "prefix": "rpam explore: error"}]


def test_the_explore_argv_is_python_m_app_serves():
    pytest.importorskip("panel")
    from rpam_explorer import serving

    assert serving.argv(port=5999, extra=["--show"]) == serving.argv(port=5999) + ["--show"]
    assert serving.argv()[2] == str(serving.APP)


@pytest.mark.parametrize("port", ["0", "65536", "http", "-1"])
def test_a_bad_port_is_one_line_and_status_2(port):
    p = run("explore", "--port", port)
    assert p.returncode == 2 and p.stdout == "" and "Traceback" not in p.stderr
    assert p.stderr.count("\n") == 1 and f"port = {port!r} is not allowed: an integer 1..65535" in p.stderr


def test_a_bad_setting_is_one_line_and_status_2():
    p = run("explore", env={"RPAM_NUM_PROCS": "two"})
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert p.stderr.strip() == "rpam explore: error: RPAM_NUM_PROCS = 'two' is not allowed: an integer >= 1 (default 1)"


def test_exercises_names_the_teachers_file_for_the_server(monkeypatch, tmp_path):
    """``--exercises FILE``: the server is started with RPAM_EXERCISES_FILE set to the file's
    absolute path (serving/catalogue.py reads and checks it as it would the environment's)."""
    pytest.importorskip("panel")
    from rpam_explorer import serving

    seen = []
    monkeypatch.setenv("RPAM_EXERCISES_FILE", "")  # so that the command's own setting is undone after
    monkeypatch.delenv("RPAM_EXERCISES_FILE")
    monkeypatch.setattr(serving, "main", lambda **kw: seen.append(os.environ.get("RPAM_EXERCISES_FILE")) or 0)
    monkeypatch.setattr(sys, "argv", ["some_program.py"])
    monkeypatch.chdir(tmp_path)
    assert main(["explore", "--exercises", "mine.toml"]) == 0
    assert seen == [str(tmp_path / "mine.toml")]


def test_a_bad_file_of_exercises_is_one_line_and_status_2(tmp_path):
    p = run("explore", "--exercises", str(tmp_path / "none.toml"))
    assert p.returncode == 2 and "Traceback" not in p.stderr and p.stderr.count("\n") == 1, p.stderr
    assert p.stderr.startswith(f"rpam explore: error: RPAM_EXERCISES_FILE = {str(tmp_path / 'none.toml')!r}: "
                               "cannot be read"), p.stderr


def test_without_the_app_extra_one_line_names_the_install_command(monkeypatch, capsys):
    real = _cli_explore.importlib.util.find_spec
    monkeypatch.setattr(_cli_explore.importlib.util, "find_spec",
                        lambda name, *a: None if name in ("panel", "holoviews") else real(name, *a))
    assert main(["explore", "--port", "5999"]) == 2
    out = capsys.readouterr()
    assert out.out == "" and out.err.count("\n") == 1
    assert out.err == ('rpam explore: error: the explorer needs the [app] extra (panel, holoviews not installed): '
                       'pip install "rpam[app]"\n')
