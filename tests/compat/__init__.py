"""The compatibility smoke: the explorer served from the lock and from the oldest supported
Panel/Bokeh (tests/run.sh builds that venv)."""
