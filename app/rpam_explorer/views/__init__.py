"""The explorer's views, one module each, every one reading the session's state
(state.SessionState) and rpam's results: the curves (curves.py, with the guided tours,
tours.py, and the eps_v plot, volume_plot.py, over the figures of plots.py), the element
(element.py, with its GIF, gif.py and gif_worker.py), the lock map (lockmap.py), the
calibration (calibration.py) and the data (data.py, with uploads.py), and their controls
(controls.py, flow_controls.py, messages.py)."""
