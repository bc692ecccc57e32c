"""The figures and the table of docs/dem.md from the shipped DEM data set (rpam._dem.data).

    python docs/dem_figures.py            # writes docs/figures/dem-NAME.png, prints the table

Every number comes from rpam's public API (rpam.read_measured, rpam.compare, rpam.fit) on the
shipped files; matplotlib only draws them.
"""

import os
import sys

import numpy as np

import rpam
from rpam._dem import dataset_names, dataset_path

HERE = os.path.dirname(os.path.abspath(__file__))


def summarize(name):
    m = rpam.read_measured(dataset_path(name))
    c = rpam.compare(m, intervals=True)  # errors="auto": AR(1) for every model where the residuals say so
    cw = rpam.compare(m, errors="white")
    best = c.best
    rev = rpam.fit(m, "revised-double-shearing", free=["h"])  # auto: rho profiled with h
    rev_w = rpam.fit(m, "revised-double-shearing", free=["h"], errors="white")
    ds = rpam.fit(m, "double-shearing", free=["phi"])
    i_best = np.asarray(best.result.i) if best.result is not None else None
    cols = {k: np.asarray(v) for k, v in rpam.read_csv(dataset_path(name))[1].items()}
    return {
        "name": name, "m": m, "c": c, "cw": cw, "best": best, "rev": rev, "rev_w": rev_w, "ds": ds, "cols": cols,
        "mean_i": float(np.mean(m.i)), "mean_i_best": float(np.mean(np.asarray(best.result.i)))
        if i_best is not None else float("nan"),
        "mean_i_rev": float(np.mean(np.asarray(rev.result.i))),
        "mean_I": float(m.meta["dem_inertial_number_mean"]), "wall": float(m.meta["dem_wall_s"]),
        "ps": float(m.meta["dem_particle_steps_per_s"]), "phi_m": float(m.meta["phi_deg"]),
    }


def interval(f, p):
    iv = f.intervals[p]
    return iv.text() + ("" if iv.closed else f" ({iv.label})")


def table(rows):
    out = ["| run | wall [s] | particle-steps/s | mean I | phi_m [deg] | ranked first, white noise (weight) "
           "| ranked first, AR(1) errors (weight), rho | revised: h, white-noise 95 % interval "
           "| revised: h, AR(1) 95 % interval (rho; n_eff of n) | RMS [deg] | double-shearing: phi | "
           "mean i DEM / best / revised [deg] |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        b, c, cw, rev, rw = r["best"], r["c"], r["cw"], r["rev"], r["rev_w"]
        w, ww = c.weights[0], cw.weights[0]
        best_txt = f"{b.model} ({w:.2f})" + (f", rho = {c.rho:.3f}" if c.errors == "ar1" else " (white)")
        if b.free:
            best_txt += ": " + ", ".join(b.estimate_text(p) for p in b.free)
        ar1 = (f"{rev.estimate_text('h')} {interval(rev, 'h')} ({rev.rho:.3f}; {rev.n_effective:.0f} of {rev.n})"
               if rev.errors == "ar1"
               else "white chosen (r1 = {:.2f})".format(rev.autocorrelation))
        out.append(f"| {r['name']} | {r['wall']:.0f} | {r['ps']:.3g} | {r['mean_I']:.2g} | {r['phi_m']:.1f} | "
                   f"{cw.best.model} ({ww:.2f}) | {best_txt} | {rw.estimate_text('h')} {interval(rw, 'h')} | "
                   f"{ar1} | {b.rms:.2f} | {r['ds'].estimate_text('phi')} | "
                   f"{r['mean_i']:.2f} / {r['mean_i_best']:.2f} / {r['mean_i_rev']:.2f} |")
    return "\n".join(out)


def figure(r, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m, b, c = r["m"], r["best"], r["cols"]
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.6))
    ax[0].plot(m.t, m.theta_T, ".", ms=3, label="DEM theta_T")
    ax[0].plot(m.t, m.theta_D, "k-", lw=1, label="theta_D")
    ax[0].plot(np.asarray(b.result.t), np.asarray(b.result.theta_T), "r-", lw=1, label=f"best: {b.model}")
    ax[0].set_xlabel("t [s]"), ax[0].set_ylabel("angle [deg]"), ax[0].legend(fontsize=7)
    ax[1].plot(m.theta_D, m.i, ".", ms=3, label="DEM")
    ax[1].plot(np.asarray(b.result.theta_D), np.asarray(b.result.i), "r-", lw=1, label=b.model)
    ax[1].set_xlabel("theta_D [deg]"), ax[1].set_ylabel("i [deg]"), ax[1].legend(fontsize=7)
    ax[2].plot(m.t, c["fabric_deg"] - 90.0, ".", ms=3, label="fabric direction - 90")
    ax[2].plot(m.t, m.theta_T, ".", ms=2, label="theta_T")
    ax2 = ax[2].twinx()
    ax2.plot(m.t, c["Z"], "g-", lw=0.8), ax2.set_ylabel("Z", color="g")
    ax[2].set_xlabel("t [s]"), ax[2].set_ylabel("angle [deg]"), ax[2].legend(fontsize=7)
    fig.suptitle(r["name"], fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(names=None):
    rows = [summarize(n) for n in (names or dataset_names())]
    for r in rows:
        figure(r, os.path.join(HERE, "figures", f"dem-{r['name']}.png"))
    print(table(rows))


if __name__ == "__main__":
    main(sys.argv[1:])
