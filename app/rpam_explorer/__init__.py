"""The rpam explorer (Panel): a thin layer over rpam, one Explorer per browser session.

The package's parts: the session (explorer.py, state.py, query.py), its views (views/), how it
is served (serving/), the patches of Panel and Bokeh (patches/, each registered and gated by
version) and the supported versions (compat.py). Nothing of Panel is imported until a name is
asked for: where the installed Panel or Bokeh is outside the supported window, ``Explorer()``
raises compat.UnsupportedVersions with one line saying what to install.
"""

__all__ = ["Explorer", "apply_nodelay"]


def __getattr__(name):
    if name == "Explorer":
        from . import compat

        message = compat.problem()
        if message is not None:
            return _unsupported(message)
        from .explorer import Explorer

        return Explorer
    if name == "apply_nodelay":
        from .patches.nodelay import apply_nodelay

        return apply_nodelay
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _unsupported(message):
    from .compat import UnsupportedVersions

    class Explorer:
        """Stands in for the explorer where Panel or Bokeh is outside the supported window."""

        def __init__(self, *args, **kwargs):
            raise UnsupportedVersions(message)

    return Explorer
