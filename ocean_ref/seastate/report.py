"""The report of ``ocean-ref waves``: plots, a summary table, ``report.md`` / ``report.html`` and
``stats.json``, written into a temporary folder that is renamed onto the output folder at the end.

Plots (matplotlib's object API on an Agg canvas, :func:`ocean_ref.report.new_figure`):

* ``spectrum.png``: the omnidirectional wavenumber spectrum recovered from the surface (with its
  interval) and the frequency spectrum of eta(t), log-log, against the Pierson-Moskowitz spectrum of
  the scene's wind (in k through the deep-water Jacobian ``S(k) = S(omega) d omega/dk``,
  ``d omega/dk = g / (2 omega)``);
* ``slopes.png``: slope variance upwind, crosswind and total of the resolved surface (and with the
  normal map) against Cox & Munk (bars: their scatter);
* ``whitecap.png``: coverage of ``J < threshold`` against the threshold, with Monahan's coverage;
* ``directions.png``: the directional distribution relative to the wind.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from . import relations as rel
from .stats import SeaStateStats, unresolved


def _speed(q: dict) -> str:
    lo, hi = q["phase_speed_interval"]
    return f"{q['phase_speed']:.4g} [{lo:.4g}, {hi:.4g}]"


def _label(ax, xlabel: str, ylabel: str, title: str, legend: bool = True) -> None:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    if legend:
        ax.legend(fontsize=8)


def summary_rows(st: SeaStateStats) -> list[list]:
    """(quantity, simulated [95 % interval], reference, reference source) rows."""
    ref = st.references
    cm = ref["cox_munk"]
    r = st.resolved_slopes
    rows = [["Hs (m)", f"{st.hs} (ensemble {st.hs_ensemble.lo:.4g}-{st.hs_ensemble.hi:.4g})",
             f"{ref['pm_hs']:.4g} (log-law U19.5: {ref['pm_hs_log_law']:.4g})", "Pierson-Moskowitz"]]
    tp = st.peak_period
    if tp is not None:
        pm_tp = f"{ref['pm_peak_period']:.4g}" if ref["pm_peak_period"] else "–"
        rows.append(["peak period (s)", str(tp), pm_tp,
                     "Pierson-Moskowitz"])
    for k in ("upwind", "crosswind", "total"):
        rows.append([f"slope variance {k}, surface", str(st.slopes[k]), f"{cm[k][0]:.4g} ± {cm[k][1]:g}",
                     "Cox & Munk 1954 (clean)"])
    if st.slopes_bumped is not None:
        for k in ("upwind", "crosswind", "total"):
            rows.append([f"slope variance {k}, surface + normal map", str(r[k]),
                         f"{cm[k][0]:.4g} ± {cm[k][1]:g}", "Cox & Munk 1954 (clean)"])
    un = unresolved(st)
    rows.append(["resolved fraction of the Cox-Munk total", f"{r['total'].value / cm['total'][0]:.3g}", "1",
                 ""])
    rows.append(["unresolved slope variance (total)", str(un["total"]), "", "Cox-Munk - resolved, >= 0"])
    rows.append(["whitecap coverage J < 0 (fold)", str(st.whitecap[0.0]), f"{ref['monahan_coverage']:.4g}",
                 "Monahan & O'Muircheartaigh 1980"])
    ft = st.foam_threshold
    rows.append([f"whitecap coverage J < {ft:g} (shading.foam_threshold)", str(st.whitecap[ft]),
                 f"{ref['monahan_coverage']:.4g}", "Monahan & O'Muircheartaigh 1980"])
    if st.phase_speed:
        p = st.phase_speed[0]
        rows.append([f"phase speed of the dominant waves (m/s), k = {p['k']:.4g} rad/m",
                     _speed(p),
                     f"{p['dispersion_speed']:.4g}", "deep water, c = sqrt(g/k)"])
    return rows


# ----------------------------------------------------------------------------------------------------
# plots
def spectrum_png(st: SeaStateStats) -> bytes:
    from ..report import figure_png, new_figure

    fig = new_figure(9.0, 3.6)
    a1, a2 = fig.subplots(1, 2)
    ref = st.references
    o = st.omni
    k = np.asarray(o["k"])
    ok = (k > 0) & (np.asarray(o["S"]) > 0)
    a1.fill_between(k[ok], np.maximum(np.asarray(o["lo"])[ok], 1e-12), np.asarray(o["hi"])[ok], alpha=0.3,
                    color="C0", lw=0)
    a1.loglog(k[ok], np.asarray(o["S"])[ok], color="C0", label=f"{st.strategy} (95 % band)")
    kk = np.geomspace(max(k[1], 1e-3), o["kmax"], 200)
    w = np.asarray(rel.omega_of_k(kk))
    pm_k = rel.pm_spectrum(w, ref["u19_5"]) * (rel.G / (2.0 * w))
    a1.loglog(kk, np.maximum(pm_k, 1e-12), "k--", label=f"PM, U10 = {st.wind_u10:g} m/s")
    top = max(float(np.max(np.asarray(o["S"])[ok], initial=1e-6)), float(np.max(pm_k)))
    a1.set_ylim(top * 1e-7, top * 3)
    _label(a1, "wavenumber |k| (rad/m)", "S(k) (m^2 m/rad)", "omnidirectional wavenumber spectrum")
    if st.freq is not None:
        wf, Sf = st.freq
        m = (wf > 0) & (Sf > 0)
        a2.loglog(wf[m], Sf[m], color="C1", label=f"{st.strategy}, eta(t) at points")
        ww = np.geomspace(max(wf[1], 1e-3), wf[-1], 200)
        pm_w = rel.pm_spectrum(ww, ref["u19_5"])
        a2.loglog(ww, np.maximum(pm_w, 1e-12), "k--", label="PM")
        a2.axvline(ref["pm_peak_omega"], color="k", lw=0.6, ls=":")
        top = max(float(np.max(Sf[m], initial=1e-6)), float(np.max(pm_w)))
        a2.set_ylim(top * 1e-7, top * 3)
        _label(a2, "omega (rad/s)", "S(omega) (m^2 s/rad)", "frequency spectrum")
    return figure_png(fig)


def slopes_png(st: SeaStateStats) -> bytes:
    from ..report import figure_png, new_figure

    fig = new_figure(6.0, 3.4)
    ax = fig.subplots()
    keys = ("upwind", "crosswind", "total")
    cm = st.references["cox_munk"]
    groups = [("surface", st.slopes)]
    if st.slopes_bumped is not None:
        groups.append(("surface + normal map", st.slopes_bumped))
    width = 0.8 / (len(groups) + 1)
    x = np.arange(len(keys))
    for i, (label, d) in enumerate(groups):
        v = np.array([d[k].value for k in keys])
        err = np.array([[d[k].value - d[k].lo for k in keys], [d[k].hi - d[k].value for k in keys]])
        ax.bar(x + i * width, v, width, yerr=err, capsize=3, label=label)
    ax.bar(x + len(groups) * width, [cm[k][0] for k in keys], width, yerr=[cm[k][1] for k in keys],
           capsize=3, color="0.6", label=f"Cox & Munk, U12.5 = {st.references['u12_5']:.3g} m/s")
    ax.set_xticks(x + width * len(groups) / 2, keys)
    _label(ax, "", "mean-square slope", f"slope variance, {st.strategy}")
    return figure_png(fig)


def whitecap_png(st: SeaStateStats) -> bytes:
    from ..report import figure_png, new_figure

    fig = new_figure(6.0, 3.4)
    ax = fig.subplots()
    th = sorted(st.whitecap)
    v = np.array([st.whitecap[t].value for t in th])
    lo = np.array([st.whitecap[t].lo for t in th])
    hi = np.array([st.whitecap[t].hi for t in th])
    ax.fill_between(th, lo, hi, alpha=0.3, lw=0)
    ax.plot(th, v, marker=".", label=f"{st.strategy}: area with J < threshold")
    ax.axhline(st.references["monahan_coverage"], color="k", ls="--",
               label=f"Monahan & O'Muircheartaigh, U10 = {st.wind_u10:g} m/s")
    ax.axvline(0.0, color="0.5", lw=0.6)
    ax.axvline(st.foam_threshold, color="C3", lw=0.6, ls=":", label="shading.foam_threshold")
    ax.set_yscale("symlog", linthresh=1e-4)
    _label(ax, "Jacobian threshold", "coverage", "whitecap coverage")
    return figure_png(fig)


def directions_png(st: SeaStateStats) -> bytes:
    from ..report import figure_png, new_figure

    fig = new_figure(6.0, 3.2)
    ax = fig.subplots()
    d = st.directional
    ax.step(d["theta_deg"], d["D"], where="mid")
    _label(ax, "direction of travel relative to the wind (deg)", "D(theta) (1/rad)",
           f"directional distribution: mean {d['mean_direction_deg']:.3g} deg, "
           f"spread {d['spread_deg']:.3g} deg",
           legend=False)
    return figure_png(fig)


# ----------------------------------------------------------------------------------------------------
# the report
def build_report(st: SeaStateStats, command: str = ""):
    """The :class:`ocean_ref.report.Report` of a measurement (sections, tables, plots)."""
    from ..report import Image, Report, Section, Table

    p = st.plan
    sampling = (f"{p.frames} frames every {p.interval:g} s from t = {p.start:g} s; a {p.grid}x{p.grid} grid "
                f"over {p.extent:g} m ({p.spacing:g} m spacing); {p.points} random points per frame for "
                f"the normal map; 95 % intervals from {p.n_batches} batch means")
    secs = [Section("Sea state against oceanography", verdict=None,
                    isolates="statistics of the simulated surface",
                    tables=[Table(["quantity", "simulated [95 % interval]", "reference", "source"],
                                  summary_rows(st), caption=sampling)],
                    notes=list(st.notes))]
    imgs = []
    if st.omni is not None:
        imgs.append(Image("spectrum.png", spectrum_png(st), "recovered spectra against Pierson-Moskowitz"))
    imgs.append(Image("slopes.png", slopes_png(st), "slope variance against Cox & Munk"))
    imgs.append(Image("whitecap.png", whitecap_png(st), "whitecap coverage against Monahan"))
    if st.directional is not None:
        imgs.append(Image("directions.png", directions_png(st), "directional distribution"))
    secs.append(Section("Plots", images=imgs))
    if st.phase_speed:
        rows = [[f"{q['k']:.4g}", f"{q['direction_deg']:.3g}", f"{q['omega']:.4g}",
                 _speed(q),
                 f"{q['dispersion_speed']:.4g}", f"{q['relative_error']:+.3g}", f"{q['energy_fraction']:.3g}"]
                for q in st.phase_speed]
        secs.append(Section("Phase speed of the dominant waves", tables=[Table(
            ["|k| (rad/m)", "direction (deg from wind)", "omega (rad/s)", "c measured (m/s)",
             "c = sqrt(g/k) (m/s)", "relative error", "energy fraction (3x3 bins)"], rows,
            caption="omega from the lag-1 cross-spectrum between frames; |k| the length of the "
                    "energy-weighted mean wavevector of the 3x3 bins around each peak")]))
    summary = (f"{st.scene}, strategy {st.strategy}, wind U10 = {st.wind_u10:g} m/s: Hs {st.hs.value:.3g} m "
               f"against PM {st.references['pm_hs']:.3g} m; resolved slope variance "
               f"{st.resolved_slopes['total'].value:.3g} against Cox-Munk "
               f"{st.references['cox_munk']['total'][0]:.3g}")
    return Report(f"ocean-ref waves: {st.scene} ({st.strategy})", summary=summary, sections=secs,
                  meta={"command": command, "plan": sampling})


def finite(data):
    """Strict JSON data (NaN and inf as None, 9 significant digits): the compare's own cleaner."""
    from ..experiments.write import clean

    return clean(data)


def is_waves_report(folder: Path) -> bool:
    """A folder ``ocean-ref waves`` wrote (so a new run may replace it)."""
    return (folder / "stats.json").is_file() and (folder / "report.md").is_file()


def write_report_dir(st: SeaStateStats, out: str | Path, command: str = "") -> dict[str, Path]:
    """Write ``report.md``, ``report.html``, the PNGs and ``stats.json`` into ``out`` atomically (a
    temporary sibling folder renamed into place; an earlier waves report there is replaced, any other
    non-empty folder is refused)."""
    from realtime.errors import ImageIOError

    from ..export.folder import write_folder_atomically
    from ..report import write_report

    out = Path(out)
    names: list[str] = []

    def fill(tmp: Path) -> None:
        names.extend(write_report(build_report(st, command), tmp))
        data = json.dumps(finite(st.to_dict()), indent=1, allow_nan=False)
        (tmp / "stats.json").write_text(data + "\n", encoding="utf-8")
        names.append("stats.json")

    write_folder_atomically(out, fill, is_waves_report, label="report", error=ImageIOError)
    return {n: out / n for n in names}
