"""FilePond, the JavaScript and CSS of Panel's FileDropper, brought into a served page only
when an upload is first shown (issue 32: a page of at most 1 MB).

Panel adds an extension's files to every page of a session that loads it
(``pn.extension("filedropper")``): eight files of FilePond and its plugins, 0.27 MB (74 KB
gzipped), in every first visit, although only the Data tab and the table flow's upload
(both built when first opened) have a dropper. Panel's FileDropper view calls ``window.FilePond`` as it is
rendered, so the files must be in the page before the dropper's model reaches it.

:class:`DropperSlot` holds a dropper's place: when shown in a served session it holds a
:class:`FilePondLoader` (a ``pn.custom.JSComponent``, public Panel API since 1.5) whose
script adds FilePond's ``<script>`` and ``<link>`` tags to the page, from this server's
static route (the files Panel ships and serves for the extension: never a CDN), and sets
its synced ``loaded`` parameter when they have loaded; the slot then puts the real
FileDropper in its place. A page where they fail to load (or take longer than
:data:`TIMEOUT_S`) shows one line instead (:data:`FAILED`), never a broken widget.
The image preview plugin (105 KB) is not loaded: the explorer's droppers take CSV files and
are made with ``previews=["pdf"]`` (uploads.csv_dropper says why not ``[]``).

Outside a server (a notebook, ``Explorer()`` in a cell) a slot holds the dropper at once,
as before: there the notebook's ``pn.extension("filedropper")`` (docs/guide/explorer.md)
loads FilePond, and the static route this loader needs is not the server's.
"""

from __future__ import annotations

import contextlib
import html
import logging

import panel as pn
import param

from ..patches import panes
from ..patches.workarounds import served  # a session of a Bokeh server: its static route is ours

#: How long the page waits for FilePond's files before it gives up [s].
TIMEOUT_S = 30
#: What a slot shows where FilePond could not be loaded ({reason}: what failed, from the page).
FAILED = ("<p class='rpam-upload-failed'>The file upload could not be loaded in this page "
          "({reason}); reload the page to try again.</p>")


def filepond_files(previews=()):
    """(scripts, stylesheets) of Panel's FileDropper as this server serves them: the paths of
    the files Panel bundles for it (its Bokeh model's ``__javascript__`` and ``__css__``),
    relative to the page (Panel's ``rel_path`` in front, as Panel writes its own), with
    ``?v=`` Panel's version (the files change only with it, so a browser may keep them).
    The preview plugins not in ``previews`` are left out (an empty list is the browser's
    default, both: uploads.csv_dropper); a file Panel has no bundled copy of (a CDN address)
    is left out too: the explorer loads nothing from elsewhere."""
    from panel.models.file_dropper import FileDropper

    rel = pn.state.rel_path
    previews = list(previews) or ["image", "pdf"]
    unused = [f"plugin-{p}-preview" for p in ("image", "pdf") if p not in previews]

    def local(paths):
        out = []
        for path in paths:
            path = str(path)
            if "://" in path or path.startswith("//") or any(u in path for u in unused):
                continue
            out.append(f"{rel}/{path}?v={pn.__version__}" if rel else f"{path}?v={pn.__version__}")
        return out

    return local(FileDropper.__javascript__), local(FileDropper.__css__)


class FilePondLoader(pn.custom.JSComponent):
    """Loads FilePond's files (``scripts``, ``stylesheets``) into the page once (a second
    loader in the same page waits for the first), then sets ``loaded``; or sets ``failed`` to
    what went wrong. Shows "Loading the upload…" meanwhile."""

    scripts = param.List(default=[], item_type=str)
    sheets = param.List(default=[], item_type=str)
    timeout_s = param.Number(default=TIMEOUT_S)
    loaded = param.Boolean(default=False)
    failed = param.String(default="")

    _esm = """
export function render({ model, el }) {
  el.textContent = "Loading the upload…";
  const w = window;
  const add = (tag, attrs) => new Promise((resolve, reject) => {
    const node = document.createElement(tag);
    Object.assign(node, attrs);
    node.onload = () => resolve();
    node.onerror = () => reject(new Error(`${attrs.src || attrs.href} did not load`));
    document.head.appendChild(node);
  });
  if (!w.rpamFilePond) {
    w.rpamFilePond = w.FilePond ? Promise.resolve() : new Promise((resolve, reject) => {
      const timer = setTimeout(() => reject(new Error(`no answer in ${model.timeout_s} s`)),
                               1000 * model.timeout_s);
      Promise.all([
        ...model.sheets.map((href) => add("link", { rel: "stylesheet", href })),
        // in parallel, run in this order (async = false)
        ...model.scripts.map((src) => add("script", { src, async: false })),
      ]).then(() => {
        clearTimeout(timer);
        w.FilePond ? resolve() : reject(new Error("FilePond missing after its script ran"));
      }, (err) => { clearTimeout(timer); reject(err); });
    });
  }
  const mine = w.rpamFilePond;
  mine.then(() => { model.loaded = true; }, (err) => {
    if (w.rpamFilePond === mine) w.rpamFilePond = null;  // a later upload may try again
    el.textContent = "The file upload could not be loaded.";
    model.failed = String((err && err.message) || err);
  });
}
"""


@contextlib.contextmanager
def _known_extension():
    """Panel's warning that the 'filedropper' extension was not loaded (it checks the
    session's ``pn.extension`` list, which names only what the page was sent with) left out
    while a dropper's model is made: FilePondLoader has loaded it. The list itself is not
    changed, since Panel renders every later page of the process from the first session's
    (--reuse-sessions): adding to it would put FilePond back in every page."""

    class Drop(logging.Filter):
        def filter(self, record):
            return "'filedropper' extension was not loaded" not in record.getMessage()

    # Panel warns through param's logger of ``param.main`` (a logger's filter sees only its own records)
    loggers, drop = [logging.getLogger("param"), logging.getLogger("param.main")], Drop()
    for logger in loggers:
        logger.addFilter(drop)
    try:
        yield
    finally:
        for logger in loggers:
            logger.removeFilter(drop)


class DropperSlot:
    """The place of one FileDropper (``dropper``): ``panel`` (a Column) is empty until
    :meth:`show`, which puts the dropper in it, after FilePond is loaded into a served page
    (module docstring). ``lazy`` None: lazy in a served session only."""

    def __init__(self, dropper, lazy=None, **layout):
        self.dropper = dropper
        self.lazy = lazy
        self.panel = pn.Column(margin=0, **layout)
        self.loader = None
        self.status = "empty"  # empty, loading, ready, failed

    def show(self):
        """Fill the slot (once): the dropper, or the loader that brings it."""
        if self.status != "empty":
            return
        lazy = served() if self.lazy is None else self.lazy
        if not lazy:
            self._place_dropper()
            return
        scripts, css = filepond_files(self.dropper.previews)
        if not scripts:
            self._fail("Panel ships no copy of FilePond to serve")
            return
        self.status = "loading"
        self.loader = FilePondLoader(scripts=scripts, sheets=css, min_height=40, margin=(5, 10),
                                     css_classes=["rpam-upload-loading"])
        self.loader.param.watch(self._loaded, "loaded")
        self.loader.param.watch(self._failed, "failed")
        self.panel.objects = [self.loader]

    def _place_dropper(self):
        self.status = "ready"
        with _known_extension():
            self.panel.objects = [self.dropper]

    def _loaded(self, event):
        if event.new and self.status == "loading":
            self._place_dropper()

    def _failed(self, event):
        if event.new and self.status == "loading":
            self._fail(event.new)

    def _fail(self, reason):
        self.status = "failed"
        self.panel.objects = [panes.HTML(FAILED.format(reason=html.escape(str(reason))),
                                         css_classes=["rpam-upload-failed"], margin=(0, 10))]
