"""The rpam explorer (Panel): a thin layer over rpam, one Explorer per browser session."""

from .explorer import Explorer
from .patches.nodelay import apply_nodelay

__all__ = ["Explorer", "apply_nodelay"]
