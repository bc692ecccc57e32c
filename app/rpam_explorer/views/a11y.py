"""The page's accessibility and the layout chosen from the viewport (issue 32), browser-side.

Panel and Bokeh give their widgets no way to set an accessible name, and draw some controls
as icon buttons (the player's, the number boxes' step buttons) and sliders' handles without
one. One script, sent with each session and run once the document is ready, walks the page
(shadow roots included, and again when a view is added, e.g. a tab built when first shown)
and, where an element has no name of its own:

- names the player's buttons and its range input, the number boxes' step buttons ("Increase
  φ …"), the sliders' handles (the names of :func:`install`'s ``names``: the state's labels)
  and the groups of buttons (presets, layout, plot i against);
- makes the tab headers a tablist (arrow keys move between tabs, Enter or Space opens one),
  and Enter or Space on a download button start its download (Panel's listens on its link);
- marks the page's root as its main landmark, and the text alternatives of the plots
  (``.rpam-alt``) as polite live regions, so that a screen reader reads them when they change;
- adds one style sheet to every shadow root: a visible focus ring, and where the viewport is
  narrow or the pointer coarse (a phone, a tablet) touch targets of at least 44×44 CSS px
  and text of at least 14 CSS px (in a served page each root has it from when it is made,
  :data:`PAGE_TEMPLATE`; the walk adds it where that has not run).

When the link names no layout, the session is built in the phone layout where the page's
User-Agent says a phone (:func:`layout_of_agent`), else in the full one; a page whose
viewport asks for another (at most :data:`PHONE_MAX` px wide: the phone's, narrower than
:data:`TABLET_BELOW` px: the tablet's) opens itself again in it (:data:`PAGE_TEMPLATE`:
before any of the page's scripts runs, so no session is built twice).

Nothing here computes: every text it places was made by the server (the labels) or by rpam
(the text alternatives, rpam.describe_plots).
"""

from __future__ import annotations

import json

from bokeh.models import CustomJS

#: Widest viewport [CSS px] given the phone layout (a phone held upright).
PHONE_MAX = 600
#: Or at most this high [CSS px] and narrower than TABLET_BELOW: a phone held sideways (844×390),
#: whose plots must be short enough for its height.
PHONE_LOW = 500
#: Viewports narrower than this [CSS px] get the tablet layout (one column) unless a phone's.
TABLET_BELOW = 1200

#: The player's buttons by class (Panel's Player draws icons only).
PLAYER_BUTTONS = {"slower": "Slower", "first": "First time step", "previous": "Previous time step",
                  "reverse": "Play backwards", "pause": "Pause", "play": "Play",
                  "next": "Next time step", "last": "Last time step", "faster": "Faster"}

CSS = """
code { color: #1d3f73; }
.alert-warning { color: #664d03 !important; }
:focus-visible { outline: 3px solid #1a4f8b !important; outline-offset: 2px; }
.noUi-handle:focus, .noUi-handle:focus-visible { outline: 3px solid #1a4f8b !important; }
@media (max-width: %(tablet)dpx), (pointer: coarse) {
  :host { --bokeh-font-size: 14px; --font-size: 14px; font-size: max(14px, 1em); }
  .bk-btn, button, select, .bk-input:not([type=checkbox]):not([type=radio]) {
    min-height: 44px; font-size: 14px; }
  .bk-btn, button { min-width: 44px; }
  button { transform: none !important; max-width: none !important; }
  div:has(> button.play) { flex-wrap: wrap; }
  :host(.bk-panel-models-widgets-Player) { height: auto !important; }
  label, p, li, .bk-tab, .pn-player-title, .markdown { font-size: max(14px, 1em); }
  .bk-input-group label, .bk-checkbox-group label { min-height: 44px; display: flex; align-items: center; }
  input[type=checkbox], input[type=radio] { width: 22px; height: 22px; }
  .bk-tab { min-height: 44px; display: flex; align-items: center; padding: 0 14px; }
  .noUi-horizontal { height: 14px; margin: 15px 22px; }
  .noUi-horizontal .noUi-handle { width: 44px; height: 44px; top: -16px; right: -22px; border-radius: 22px; }
  .noUi-horizontal .noUi-handle:before, .noUi-horizontal .noUi-handle:after { top: 14px; left: 18px; }
  .noUi-horizontal .noUi-handle:after { left: 24px; }
  .bk-spin-btn { display: none !important; }
  .bk-header, .bk-headers-wrapper, .bk-headers { flex-wrap: wrap; }
  :host(.bk-CanvasPanel) { overflow: hidden; }
  /* a Row as narrow as the screen, its objects one under another where they do not fit */
  :host(.bk-Row) { flex-wrap: wrap !important; min-width: 0 !important; }
  .bk-inline { flex-wrap: wrap !important; }
  :host(.bk-CheckboxGroup), :host(.bk-RadioGroup) { min-width: 0 !important; max-width: 100%%; }
  :host(.bk-panel-models-layout-Column), :host(.bk-Column), :host(.bk-panel-models-tabs-Tabs) {
    min-width: 0 !important; }
}
""" % {"tablet": TABLET_BELOW - 1}

SCRIPT = r"""
const A11Y = window.rpamA11y = window.rpamA11y || {roots: new WeakSet(), observed: new WeakSet(), timer: null};
const sheet = A11Y.sheet || (A11Y.sheet = new CSSStyleSheet());
if (!A11Y.sheetText) { sheet.replaceSync(css); A11Y.sheetText = true; }

function label_text(root) {
  const l = root.querySelector('label') || root.querySelector('.bk-slider-title');
  return l ? l.textContent.trim() : '';
}
function host_name(node) {
  // the name from the rpam-* class of the nearest host (the state's label of that control)
  for (let n = node; n; ) {
    const host = n.getRootNode && n.getRootNode().host;
    if (!host) break;
    for (const c of host.classList) if (names[c]) return names[c];
    n = host;
  }
  return '';
}
function name(el, text) {
  if (text && !el.getAttribute('aria-label')) el.setAttribute('aria-label', text);
}
function fix(root) {
  if (!A11Y.roots.has(root)) {
    A11Y.roots.add(root);
    if (root.adoptedStyleSheets !== undefined) root.adoptedStyleSheets = [...root.adoptedStyleSheets, sheet];
  }
  for (const b of root.querySelectorAll('button.bk-spin-btn')) {
    const what = label_text(root) || host_name(b);
    name(b, (b.classList.contains('bk-spin-btn-up') ? 'Increase ' : 'Decrease ') + what);
    b.setAttribute('tabindex', '-1');  // the box takes the arrow keys; one tab stop per control
  }
  for (const b of root.querySelectorAll('button.bk-btn')) {
    // Panel's FileDownload listens on the link inside its button: a key on the button reaches it
    const a = b.querySelector(':scope > a');
    if (a && !b.rpamKeys) {
      b.rpamKeys = true;
      b.addEventListener('keydown', (ev) => {
        if (ev.key === 'Enter' || ev.key === ' ') { ev.preventDefault(); a.click(); }
      });
    }
  }
  for (const s of root.querySelectorAll('[role=slider]')) name(s, host_name(s) || label_text(root));
  for (const [cls, text] of Object.entries(player)) {
    for (const b of root.querySelectorAll('button.' + cls)) { name(b, text); b.setAttribute('title', text); }
  }
  const title = root.querySelector('.pn-player-title');
  if (title) for (const r of root.querySelectorAll('input[type=range]')) name(r, title.textContent.trim());
  for (const g of root.querySelectorAll('.bk-btn-group')) {
    if (!g.getAttribute('role')) g.setAttribute('role', 'group');
    name(g, host_name(g));
  }
  for (const h of root.querySelectorAll('.bk-header')) {
    const tabs = h.querySelectorAll('.bk-tab');
    if (!tabs.length) continue;
    h.setAttribute('role', 'tablist');
    name(h, 'Views');
    tabs.forEach((t) => {
      t.setAttribute('role', 'tab');
      const on = t.classList.contains('bk-active');
      t.setAttribute('aria-selected', on ? 'true' : 'false');
      t.setAttribute('tabindex', on ? '0' : '-1');
    });
    if (!h.rpamKeys) {
      h.rpamKeys = true;
      h.addEventListener('keydown', (ev) => {
        const all = [...h.querySelectorAll('.bk-tab')];
        const k = all.indexOf(ev.target);
        if (k < 0) return;
        let to = null;
        if (ev.key === 'ArrowRight') to = (k + 1) % all.length;
        else if (ev.key === 'ArrowLeft') to = (k - 1 + all.length) % all.length;
        else if (ev.key === 'Home') to = 0;
        else if (ev.key === 'End') to = all.length - 1;
        else if (ev.key === 'Enter' || ev.key === ' ') { ev.preventDefault(); ev.target.click(); return; }
        if (to === null) return;
        ev.preventDefault();
        all[to].click();
        all[to].focus();
      });
      h.addEventListener('click', () => setTimeout(() => fix(root), 0));
    }
  }
  for (const el of root.querySelectorAll('.rpam-alt')) {
    el.setAttribute('aria-live', 'polite');
    el.setAttribute('role', 'status');
  }
  for (const el of root.querySelectorAll('*')) {
    if (el.shadowRoot) { fix(el.shadowRoot); observe(el.shadowRoot); }
  }
}
// the text panes the server rewrites after a change hold no control: their new text is not
// walked again (the walk and its attributes were a style recalculation of each change)
const TEXT_PANES = '.rpam-readout, .rpam-cursor, .rpam-alt, .rpam-caption, .rpam-notes, .rpam-data-table';
function observe(root) {
  if (A11Y.observed.has(root)) return;
  A11Y.observed.add(root);
  if (root.host && root.host.matches && root.host.matches(TEXT_PANES)) return;
  new MutationObserver((records) => {
    if (!records.some((r) => r.target.nodeName !== 'STYLE')) return;  // Bokeh's style updates
    if (A11Y.timer === null) A11Y.timer = setTimeout(() => { A11Y.timer = null; fix(document); }, 150);
  }).observe(root, {childList: true, subtree: true});
}
const main = document.querySelector('[data-root-id]') || document.body.firstElementChild;
if (main && !document.querySelector('main, [role=main]')) main.setAttribute('role', 'main');
if (!document.documentElement.lang) document.documentElement.lang = 'en';
if (!document.adoptedStyleSheets.includes(sheet)) document.adoptedStyleSheets = [...document.adoptedStyleSheets, sheet];
fix(document);
observe(document.body);

"""


#: What a browser's User-Agent holds on a phone (MDN's advice: "Mobi" anywhere in it; a
#: phone's Chrome, Safari and Firefox all say "Mobile"): a session whose link names no layout
#: is built in the phone layout at once (:func:`layout_of_agent`), and the page's script
#: (:data:`PAGE_TEMPLATE`) reads the same text of the same string.
MOBILE_AGENT = "Mobi"


def layout_of_agent(user_agent):
    """The layout a session whose link names no layout is built in, from its page's
    ``User-Agent``: ``"phone"`` where it says :data:`MOBILE_AGENT`, else None (the
    default). The page opens itself again in another layout where its viewport says so."""
    return "phone" if MOBILE_AGENT in (user_agent or "") else None


#: The page's template: Panel's own (``base``) with the viewport a phone needs, so that it
#: lays the page out at its own width instead of a desktop's 980 px shown shrunk.
#: Its script, in the head's ``preamble`` before the page's scripts (Panel's ``postamble``
#: comes after them, which let the replaced page run BokehJS and Panel first), where the
#: link names no layout: the layout of the viewport (``phone`` at most PHONE_MAX px wide or a
#: phone held sideways, ``tablet`` narrower than TABLET_BELOW px, else ``full``) is compared
#: with the one the session is built in, which the server chose from the same User-Agent
#: (:func:`layout_of_agent`); where they differ, the page is opened again with ``layout=``
#: in its link, so that the session is built in that layout at once (the page itself holds
#: no session: --reuse-sessions, serving/__init__.py) and its link records it. The replaced
#: page's script requests, already started by the browser's preload scanner, are aborted
#: by the new page. A phone is so opened once, not twice.
#: Its second script gives the page :data:`CSS` (wrapping rows, touch sizes, the focus ring)
#: in every shadow root as the root is made (``attachShadow``, the DOM's), so that a view is
#: laid out once with it from its first frame; before, the document-ready script's walk added
#: it after the first layout (a tab drawn wide, then wrapped; on a loaded machine a test's
#: read came before the walk). The walk still adds it where this script has not run (an
#: explorer in a notebook).
PAGE_TEMPLATE = """{%% block preamble %%}{{ super() }}<meta name="viewport" content="width=device-width, initial-scale=1">
<script>(function () {
  var q = location.search;
  if (/[?&]layout=/.test(q)) return;
  var w = Math.min(window.innerWidth || 1e9, document.documentElement.clientWidth || 1e9);
  var h = Math.min(window.innerHeight || 1e9, document.documentElement.clientHeight || 1e9);
  var l = (w <= %(phone)d || (h <= %(low)d && w < %(tablet)d)) ? "phone" : (w < %(tablet)d ? "tablet" : "full");
  var built = navigator.userAgent.indexOf("%(mobile)s") >= 0 ? "phone" : "full";
  if (l !== built) location.replace(location.pathname + (q ? q + "&" : "?") + "layout=" + l + location.hash);
})();
(function () {
  if (!("adoptedStyleSheets" in ShadowRoot.prototype)) return;
  var A = window.rpamA11y = {roots: new WeakSet(), observed: new WeakSet(), timer: null,
                             sheet: new CSSStyleSheet(), sheetText: true};
  A.sheet.replaceSync(%(css)s);
  document.adoptedStyleSheets = [A.sheet];
  var attach = Element.prototype.attachShadow;
  Element.prototype.attachShadow = function (init) {
    var root = attach.call(this, init);
    root.adoptedStyleSheets = [A.sheet];
    A.roots.add(root);
    return root;
  };
})();</script>{%% endblock %%}""" % {"phone": PHONE_MAX, "tablet": TABLET_BELOW, "low": PHONE_LOW,
                                     "mobile": MOBILE_AGENT, "css": json.dumps(CSS)}


def install(doc, names):
    """Send the script with ``doc`` (run in the browser once the document is ready), and
    give the page the viewport of a phone's width (:data:`PAGE_TEMPLATE`). ``names``: {css
    class of a control: its accessible name} (the sliders' handles, the groups of buttons)."""
    doc.template = PAGE_TEMPLATE
    doc.js_on_event("document_ready", CustomJS(
        args=dict(names=dict(names), player=PLAYER_BUTTONS, css=CSS), code=SCRIPT))
