"""The data tab: a measured series (a test's θ_T(t) or i(t)) uploaded, drawn on the
explorer's θ_T–θ_D and i plots, fitted by :func:`rpam.fit` and the models ranked on it by
:func:`rpam.compare`; "Use these values" moves the explorer to the fit. Built when its tab
is first shown (the points' sources and glyphs are added to the explorer's figures when
data is first loaded, plots.py).

rpam reads and checks the upload (:func:`rpam.read_measured`, whose one-line message is
shown), fits it and formats the estimates and intervals: nothing here parses the file or
computes a number. The data's loading is the file's rpam metadata when it has it (``#
flow: ...``), else the explorer's flow settings at the time of the upload. The parameters
a fit holds fixed are the file's metadata values when it records them, else the
explorer's sliders. A bad upload or a failed fit keeps the last good data and fit.
"""

from __future__ import annotations

import dataclasses
import html
import io
import logging

import panel as pn
import param
from panel.io import hold

import rpam

from ..compat_versions import button_color, label
from ..patches import panes
from ..patches.workarounds import one_message
from ..state import FLOW_LABELS, FLOW_SETTINGS, flow_settings
from .flow_controls import safe_name
from .curves import COMPACT
from .lazy_assets import DropperSlot
from .plots import MODEL_ORDER
from .uploads import UPLOAD_MAX_BYTES, csv_dropper

log = logging.getLogger(__name__)

#: rpam's tables of what each model can fit, and what rpam.compare fits by default.
BASELINE, COMPARE_MODELS = rpam.COMPARE_BASELINE, rpam.COMPARE_MODELS
DEFAULT_FREE, MODEL_PARAMETERS = rpam.FIT_DEFAULT_FREE, rpam.FIT_PARAMETERS

#: The models a fit takes, in the explorer's drawing order (not free-rotating: a band).
FIT_MODELS = tuple(m for m in MODEL_ORDER if m in MODEL_PARAMETERS)
#: The explorer's parameter of each model parameter, and how it is named here.
PARAM_LABELS = {"h": "h [-]", "phi": "φ [°]", "theta0": "θ_T⁰ [°]", "chi": "χ [°]"}
SYMBOLS = {"h": ("h", ""), "phi": ("φ", "°"), "theta0": ("θ_T⁰", "°"), "chi": ("χ", "°"),
           "t_end": ("t_end", " s")}
_FLOW_TITLES = {v: k for k, v in FLOW_LABELS.items()}

INTRO = ("## Measured data\nUpload a test's θ_T(t) or i(t), see it on the explorer's plots, fit the "
         "model's parameters with 95 % profile-likelihood intervals (rpam.fit) and rank the models "
         "on it (rpam.compare). The measured points are drawn on the **Explorer** tab's θ_T–θ_D "
         "and i plots.")


def _free_objects(model):
    return {PARAM_LABELS[p]: p for p in MODEL_PARAMETERS[model]}


def _value(name, v):
    sym, unit = SYMBOLS.get(name, (name, ""))
    return f"{sym} = {v:.6g}{unit}" if isinstance(v, float) else f"{sym} = {v}"


def loading_text(loading):
    """The flow of a Measured's loading, one phrase: 'RPAM field (eq 8): A = 0.125664, omega = 0.314159'."""
    flow = loading["flow"]
    parts = [f"{k} = {loading[k]:.6g}" if isinstance(loading[k], float) else f"{k} = {loading[k]}"
             for k in FLOW_SETTINGS.get(flow, ()) if loading.get(k) is not None]
    return _FLOW_TITLES.get(flow, flow) + (": " + ", ".join(parts) if parts else "")


def fit_html(f, origin):
    """The fit's estimates with their intervals (as rpam formats them), then RMS, AIC, BIC,
    n, the fixed values (``origin``: where each came from) and convergence, as HTML."""
    e = html.escape
    pct = f"{100 * f.level:g} %"
    rows = [f"<p><strong>{e(f.estimate_text(p))}</strong>, {pct} {e(f.interval_text(p))}</p>" for p in f.free]
    if not f.free:
        rows.append("<p><strong>No free parameter</strong>: the model evaluated at the fixed values.</p>")
    items = [f"standard error of {e(p)} = {f.stderr[p]:.6g}" for p in f.free]
    items.append(f"RMS = {f.rms:.6g}°, n = {f.n}, k = {f.k}")
    items.append(f"AIC = {f.aic:.2f}, BIC = {f.bic:.2f} (log L = {f.log_likelihood:.2f})")
    fixed = [f"{_value(k, float(v))} ({origin.get(k, 'fixed')})" for k, v in f.fixed.items() if v is not None]
    items.append(f"model: {e(rpam.MODELS[f.model].title)}" + (f"; fixed: {e(', '.join(fixed))}" if fixed else ""))
    items.append("σ given per point" if f.sigma_known else f"σ estimated = {f.sigma:.6g}°")
    # the residuals' correlation and the error model rpam chose (docs/fitting.md)
    errors = "AR(1)" if f.errors == "ar1" else "white noise"
    rho = f", ρ = {f.rho:.3f}" if f.rho is not None else ""
    if f.autocorrelation is not None and f.n_effective is not None:
        items.append(f"errors: {errors}{rho}; residuals' lag-1 autocorrelation {f.autocorrelation:.3f}, "
                     f"effective sample size {f.n_effective:.0f} of {f.n}")
    if f.warning:
        items.append(f"<strong>{e(f.warning)}</strong>")
    if f.free:
        items.append(f"intervals: {pct} profile likelihood, {e(f.statistic)}")
    items.append(f"converged: {'yes' if f.converged else 'no'} — {e(f.message)}")
    return "".join(rows) + "<ul>" + "".join(f"<li>{x}</li>" for x in items) + "</ul>"


def ranking_html(c):
    """rpam.compare's ranking table (Comparison.rows) as an HTML table."""
    e = html.escape
    head = ["rank", "model", "estimates", "k", "RMS [°]", "AIC", "ΔAIC", "Akaike weight", "BIC",
            f"vs {rpam.MODELS[c.baseline].title}"]
    cell = "style='padding:2px 8px'"
    body = []
    for row, f in zip(c.rows(), c.fits):
        est = ", ".join(f.estimate_text(p) for p in f.free) or "–"
        beat = row["beats_baseline"]
        vs = "baseline" if beat is None else ("beats it" if beat else "does not beat it")
        cells = [str(row["rank"]), rpam.MODELS[f.model].title, est, str(row["k"]), f"{row['rms_deg']:.4g}",
                 f"{row['aic']:.2f}", f"{row['delta_aic']:.2f}", f"{row['weight']:.3f}", f"{row['bic']:.2f}", vs]
        body.append("<tr>" + "".join(f"<td {cell}>{e(x)}</td>" for x in cells) + "</tr>")
    return ("<table class='rpam-ranking'><thead><tr>" + "".join(f"<th {cell}>{e(h)}</th>" for h in head)
            + "</tr></thead><tbody>" + "".join(body) + "</tbody></table>"
            + "<p>Ranked by AIC = −2 log L + 2 k; Akaike weight = exp(−ΔAIC/2) / Σ; every model must "
              "beat the coaxial model (no parameter).</p>")


class DataSettings(param.Parameterized):
    """The data tab's settings of one session (not in the link: a link cannot carry the data)."""

    model = param.Selector(default="revised-double-shearing",
                           objects={rpam.MODELS[m].title: m for m in FIT_MODELS}, label="Model to fit")
    free = param.ListSelector(default=list(DEFAULT_FREE["revised-double-shearing"]),
                              objects=_free_objects("revised-double-shearing"),
                              label="Free parameters (the others: the file's values, else the explorer's)")
    compare_models = param.ListSelector(default=[m for m in FIT_MODELS if m in COMPARE_MODELS],
                                        objects={rpam.MODELS[m].title: m for m in FIT_MODELS},
                                        label="Models to compare (coaxial is always the baseline)")

    @param.depends("model", watch=True)
    def _free_of_model(self):
        self.param.free.objects = _free_objects(self.model)
        self.free = list(DEFAULT_FREE[self.model])


class DataView:
    """The data tab of one session: its upload, the last good data and fit, and the
    explorer's figures the points are drawn on."""

    @classmethod
    def for_explorer(cls, explorer):
        """The view of ``explorer``'s session, drawing its points on the explorer's figures."""
        return cls(explorer.state, explorer.figures)

    def __init__(self, state, figures):
        self.state = state
        self.figures = figures
        self.settings = DataSettings()
        self.measured = None  # the last good rpam.Measured
        self.from_meta = False  # its loading came from the file's metadata
        self.result = None  # the last good rpam.FitResult (of self.measured)
        self.comparison = None
        self._origin = {}
        W, p, sl = pn.widgets, self.settings.param, dict(width=320)
        mb = UPLOAD_MAX_BYTES / 1e6
        self.dropper = csv_dropper("rpam-data-upload", lambda name, data: self.receive(name, data), **sl)
        self.upload = DropperSlot(self.dropper)  # FilePond loaded into the page when shown (lazy_assets.py)
        self.note = panes.HTML(
            "<p>CSV with <code>t_s</code> [s] and <code>theta_T_deg</code> or <code>i_deg</code> [°], "
            "optionally <code>sigma_deg</code> [°] (each point's uncertainty); other columns are "
            "ignored, so an <code>rpam solve</code> output with noise added is a measured series. "
            "The loading is the file's rpam metadata, else the explorer's flow settings. "
            f"At most {mb:g} MB here.</p>", css_classes=["rpam-data-note"], margin=(0, 10), width=340)
        # rpam's shipped DEM runs (rpam.dataset_names): one loads in a click, as an upload of its file
        self.dataset = W.Select(**label("Or a DEM assembly shipped with rpam"), options=rpam.dataset_names(),
                                css_classes=["rpam-dataset"], **sl)
        self.dataset_button = W.Button(**label("Load this run"), width=320, css_classes=["rpam-dataset-load"],
                                       disabled=not self.dataset.options)
        self.dataset_button.on_click(lambda e: self.load_dataset(self.dataset.value))
        self.info = panes.HTML("<p>No data loaded.</p>", css_classes=["rpam-data-info"], margin=(0, 10))
        self.message = panes.Alert("", alert_type="danger", visible=False, margin=(0, 10),
                                   css_classes=["rpam-message", "rpam-msg-data"])
        self.widgets = {
            "model": W.Select.from_param(p.model, css_classes=["rpam-fit-model"], **sl),
            "free": W.CheckBoxGroup.from_param(p.free, inline=True, css_classes=["rpam-fit-free"]),
            "compare_models": W.CheckBoxGroup.from_param(p.compare_models, inline=False,
                                                         css_classes=["rpam-compare-models"]),
        }
        self.fit_button = W.Button(**label("Fit (rpam.fit)"), **button_color("primary"), width=320,
                                   css_classes=["rpam-fit"], disabled=True)
        self.fit_button.on_click(lambda e: self.fit())
        self.use = W.Button(**label("Use these values in the explorer"), width=320, disabled=True,
                            css_classes=["rpam-fit-use"])
        self.use.on_click(lambda e: self.apply())
        self.compare_button = W.Button(**label("Compare models (rpam.compare)"), width=320, disabled=True,
                                       css_classes=["rpam-compare"])
        self.compare_button.on_click(lambda e: self.compare())
        self.download = W.FileDownload(callback=self._csv_download, filename="rpam-fit.csv",
                                       label="Download the fit (CSV: data, fit, residuals)", width=320,
                                       disabled=True, css_classes=["rpam-fit-download"])
        self.fit_text = panes.HTML("", css_classes=["rpam-fit-result"], margin=(0, 10))
        self.applied = panes.HTML("", css_classes=["rpam-fit-applied"], margin=(0, 10))
        self.ranking = panes.HTML("", css_classes=["rpam-ranking-table"], margin=(0, 10))
        for w in [*self.widgets.values(), self.fit_button, self.use, self.compare_button,
                  self.dataset, self.dataset_button]:
            one_message(w)

    # --- the upload -------------------------------------------------------------------------
    def explorer_loading(self):
        """The explorer's flow settings as rpam's loading keywords."""
        return flow_settings(self.state.current())

    def load_dataset(self, name):
        """Load the shipped DEM run ``name`` (rpam.dataset_path) as an upload of its file would
        be: its loading comes from the file's metadata. Returns the rpam.Measured, or None (a
        message)."""
        try:
            path = rpam.dataset_path(name)
            with open(path, "rb") as f:
                data = f.read()
        except rpam.ParameterError as err:
            return self._refuse(str(err))
        return self.receive(f"{name}.csv", data)

    def receive(self, name, data):
        """Read the upload ``data`` (bytes) with rpam and draw its points. Returns the
        rpam.Measured, or None (a message; the last good data, points and fit are kept)."""
        label = safe_name(name)
        if len(data) > UPLOAD_MAX_BYTES:
            return self._refuse(f"{label}: {len(data)} bytes is more than the {UPLOAD_MAX_BYTES / 1e6:g} MB "
                                "an upload may have here")
        try:
            m = rpam.read_measured(data, name=label)
            from_meta = "flow" in m.meta
            if not from_meta:  # no loading in the file: the explorer's flow (rpam checks it again)
                again = rpam.Measured.from_arrays(m.t, **{m.kind: m.values}, sigma=m.sigma, source=m.source,
                                                  **self.explorer_loading())
                m = dataclasses.replace(again, settings=m.settings, meta=m.meta)
        except rpam.ParameterError as err:
            return self._refuse(str(err))
        except Exception as err:  # never a traceback in the page; the log keeps it
            log.exception("reading measured data failed")
            return self._refuse(f"{label}: could not read it ({type(err).__name__}: {err})")
        with hold():  # the points and the text in one message
            self.measured, self.from_meta = m, from_meta
            self.result = self.comparison = None
            self._show_message("")
            self.fit_text.object = self.applied.object = self.ranking.object = ""
            self.use.disabled = self.download.disabled = True
            self.fit_button.disabled = self.compare_button.disabled = False
            sig = "σ given per point" if m.sigma is not None else "no σ (one common σ is estimated)"
            where = "the file's metadata" if from_meta else "the explorer's flow settings"
            self.info.object = (
                f"<p><strong>{html.escape(m.source)}</strong>: {m.n} points of <code>{m.column}</code>, "
                f"t = {m.t[0]:.6g}–{m.t[-1]:.6g} s, {sig}. Loading ({where}): "
                f"{html.escape(loading_text(m.loading))}. Drawn on the Explorer tab's plots.</p>")
            self.figures.show_measured(m, self.state.x_axis)
        return m

    def _refuse(self, text):
        if self.measured is not None:
            text += f"; the data loaded before ({self.measured.source}) are kept"
        self._show_message(text)
        return None

    def _show_message(self, text):
        if self.message.object != text:
            self.message.param.update(object=text, visible=bool(text))

    # --- fitting ------------------------------------------------------------------------------
    def _fixed(self, params):
        """The explorer's values of ``params`` the data's metadata does not record (rpam
        takes the file's own), and where each fixed value comes from."""
        m, s = self.measured, self.state
        given, origin = {}, {}
        for p in params:
            if m.settings.get(p) is not None:
                origin[p] = "the file's"
                continue
            v = getattr(s, p)
            given[p] = (float(v) or None) if p == "chi" else float(v)  # chi 0: incompressible
            origin[p] = "the explorer's"
        return given, origin

    def fit(self):
        """rpam.fit of the chosen model and free parameters. Returns the FitResult, or None
        (a message; the last good fit is kept)."""
        if self.measured is None:
            self._show_message("Upload a measured CSV first.")
            return None
        model = self.settings.model
        free = [p for p in MODEL_PARAMETERS[model] if p in self.settings.free]
        fixed, origin = self._fixed([p for p in MODEL_PARAMETERS[model] if p not in free])
        try:
            f = rpam.fit(self.measured, model, free=free, **fixed)
        except rpam.ParameterError as err:
            self._show_message(f"{err}; the last good fit is kept")
            return None
        except Exception as err:
            log.exception("fit failed")
            self._show_message(f"Could not fit ({type(err).__name__}: {err}); the last good fit is kept")
            return None
        self._show_message("")
        self.result, self._origin = f, origin
        self.fit_text.object = fit_html(f, origin)
        self.applied.object = ""
        self.use.disabled = self.download.disabled = False
        self.download.filename = f"rpam-fit-{model}.csv"
        return f

    def apply(self):
        """The fit into the explorer: its parameters on the sliders, its model shown, and the
        explorer's flow and t_end set to the data's loading where they differ (one solve).
        Returns the settings changed ({name: (old, new)})."""
        f, m, s = self.result, self.measured, self.state
        if f is None:
            return {}
        new = {k: float(v) for k, v in f.parameters.items() if v is not None}
        if "chi" in f.parameters and f.parameters["chi"] is None:
            new["chi"] = 0.0  # the explorer's incompressible setting
        flow = m.loading["flow"]
        new["flow"] = flow
        for k in FLOW_SETTINGS.get(flow, ()):
            if m.loading.get(k) is not None:
                new[k] = m.loading[k]
        new["duration"], new["t_end"] = "t_end", float(m.t[-1])
        changed = {k: (getattr(s, k), v) for k, v in new.items() if getattr(s, k) != v}
        update = {k: v for k, (_, v) in changed.items()}
        if f.model not in s.models:
            update["models"] = [x for x in MODEL_ORDER if x in s.models or x == f.model]
            changed["models"] = (None, f.model)
        if update:
            s.param.update(**update)
        self.applied.object = "<p>" + html.escape(_changes_text(changed)) + "</p>"
        return changed

    def compare(self):
        """rpam.compare over the chosen models (coaxial always). Returns the Comparison, or
        None (a message; the last table is kept)."""
        if self.measured is None:
            self._show_message("Upload a measured CSV first.")
            return None
        models = [m for m in FIT_MODELS if m in self.settings.compare_models] or [BASELINE]
        fixed, _ = self._fixed(("phi", "h", "theta0", "chi"))
        try:
            c = rpam.compare(self.measured, models=models, **fixed)
        except rpam.ParameterError as err:
            self._show_message(f"{err}; the last table is kept")
            return None
        except Exception as err:
            log.exception("compare failed")
            self._show_message(f"Could not compare ({type(err).__name__}: {err}); the last table is kept")
            return None
        self._show_message("")
        self.comparison = c
        self.ranking.object = ranking_html(c)
        return c

    def csv_text(self):
        """The fit's CSV (rpam's FitResult.to_csv: the data, the fit and the residuals)."""
        return "" if self.result is None else self.result.to_csv()

    def _csv_download(self):
        return io.StringIO(self.csv_text())

    def release(self):
        self.measured = self.result = self.comparison = None

    def panel(self):
        if getattr(self, "_layout", None) is None:
            w = self.widgets
            self._intro = panes.Markdown(INTRO, margin=(0, 10), width=340)
            self._columns = (
                pn.Column(self._intro, self.note, self.upload.panel, self.dataset, self.dataset_button,
                          self.message, self.info, width=360),
                pn.Column(panes.Markdown("### Fit", margin=(0, 10)), w["model"], w["free"], self.fit_button,
                          self.fit_text, self.use, self.applied, self.download, width=460),
                pn.Column(panes.Markdown("### Compare models", margin=(0, 10)), w["compare_models"],
                          self.compare_button, self.ranking, sizing_mode="stretch_width"))
            self._row = pn.Row(sizing_mode="stretch_width")
            self._layout = pn.Column(self._row, sizing_mode="stretch_width")
            self._compact = None
            self.upload.show()  # the tab is shown: its upload brought in
            self.arrange(self.state.layout)
            self.state.param.watch(lambda e: self.arrange(e.new), ["layout"])
        return self._layout

    #: The fixed widths [px] of the full layout: the three columns, the intro, the note, the controls.
    WIDTHS = {"columns": (360, 460, None), "intro": 340, "note": 340, "controls": 320}
    #: The widest a text or control grows in one column (a tablet's 820 px is too wide to read).
    COMPACT_MAX = 620

    def _controls(self):
        return [self.dropper, self.dataset, self.dataset_button, self.widgets["model"], self.fit_button,
                self.use, self.compare_button, self.download]

    def arrange(self, layout):
        """The three columns side by side at their widths, or (the phone and tablet layouts) one
        under another, as wide as the screen up to COMPACT_MAX px, so that the tab never
        scrolls sideways (its 360 + 460 px columns were wider than a 390 px phone)."""
        compact = layout in COMPACT
        if compact == self._compact:
            return
        self._compact = compact
        if compact:
            fit = dict(width=None, sizing_mode="stretch_width", max_width=self.COMPACT_MAX)
            for col in self._columns:
                col.param.update(**fit)
            for obj in (self._intro, self.note, *self._controls()):
                obj.param.update(**fit)
            self.upload.panel.sizing_mode = "stretch_width"
            self._row.objects = []
            self._layout.objects = list(self._columns)
        else:
            for col, width in zip(self._columns, self.WIDTHS["columns"]):
                col.param.update(width=width, sizing_mode="stretch_width" if width is None else None,
                                 max_width=None)
            for obj, width in ((self._intro, self.WIDTHS["intro"]), (self.note, self.WIDTHS["note"])):
                obj.param.update(width=width, sizing_mode=None, max_width=None)
            for obj in self._controls():
                obj.param.update(width=self.WIDTHS["controls"], sizing_mode=None, max_width=None)
            self.upload.panel.sizing_mode = None
            self._layout.objects = [self._row]
            self._row.objects = list(self._columns)


def _changes_text(changed):
    """'Moved in the explorer: h = 2 → 2.0003; shown: Revised double-shearing; ...'."""
    if not changed:
        return "The explorer already shows these values."
    parts = []
    for k, (old, new) in changed.items():
        if k == "models":
            parts.append(f"shown: {rpam.MODELS[new].title} added")
        elif k == "flow":
            parts.append(f"flow: {_FLOW_TITLES.get(old, old)} → {_FLOW_TITLES.get(new, new)}")
        elif k == "duration":
            parts.append("duration given as t_end")
        elif isinstance(new, float):
            sym, unit = SYMBOLS.get(k, (k, ""))
            parts.append(f"{sym}: {old:.6g} → {new:.6g}{unit}")
        else:
            parts.append(f"{k}: {old} → {new}")
    return "Moved in the explorer: " + "; ".join(parts) + "."
