"""Campaign report: pass rates (Wilson 95 %), percentiles, worst flights,
SMC-against-GS paired ratios, sensitivity, figures. Reads the rows and
series on disk only (results.py), so a report can be redone at any time.

Sensitivity: Spearman rank correlation of each key metric with every
dispersed input (any design), and first-order Sobol indices estimated by
RBD-FAST through SALib (``SALib.analyze.rbd_fast``) from the same sample,
which needs no special design (it is meant for Latin hypercubes; it is
reported for every sampler, with its confidence note).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from harness.montecarlo.campaign import Campaign
from harness.montecarlo.engine import METRIC_UNITS
from harness.montecarlo.results import ResultStore
from harness.montecarlo.sampling import correlate, unit_design
from harness.montecarlo.verdict import campaign_rule, requirements

KEY_METRICS = ("rate_err_max", "angle_err_max", "alpha_peak", "qbar_alpha_peak", "delta_peak")
TRACKING = ("rate_err_rms", "rate_err_max", "angle_err_rms", "angle_err_max", "effort")
PCTS = (50, 90, 99)


def severity(c: Campaign, rows: dict[str, np.ndarray]) -> np.ndarray:
    """Worst metric-to-limit ratio of each row (> 1 fails; inf if not finite)."""
    req = requirements(c)
    s = np.zeros(rows["flight"].size)
    for name, lim in req.items():
        v = rows[name].astype(float)
        if lim > 0:
            r = v / lim
        else:
            r = np.where(v <= lim, 0.0, np.inf)
        s = np.maximum(s, np.where(np.isfinite(r), r, np.inf))
    return s


def analyse(c: Campaign, store: ResultStore) -> dict[str, Any]:
    rows = store.read_rows()
    variants = [f"{ct}/{ar}" for ct, ar in c.variants]
    rep: dict[str, Any] = {"campaign": c.name, "flights": int(c.flights), "seed": c.seed,
                           "sampler": c.sampler, "requirements": requirements(c)}
    present = np.unique(rows["flight"]).size
    rep["flights_present"] = int(present)
    sev = severity(c, rows)
    rows["severity"] = sev
    counts = {}
    for v in variants:
        sel = rows["variant"] == v
        counts[v] = (int(np.sum(rows["pass"][sel])), int(np.sum(sel)))
    rep["rule"] = campaign_rule(c, counts)
    # percentiles
    pct: dict[str, dict[str, dict[str, float]]] = {}
    for v in variants:
        sel = rows["variant"] == v
        pct[v] = {}
        for m in METRIC_UNITS:
            x = rows[m][sel].astype(float)
            pct[v][m] = {f"p{p}": float(np.percentile(x, p)) for p in PCTS}
            pct[v][m]["max"] = float(np.max(x))
    rep["percentiles"] = pct
    # worst flights
    dispersed = [p.name for p in c.dispersed]
    u_all = (correlate(c, unit_design(c, 0, c.flights)) if dispersed
             else np.zeros((c.flights, 0)))
    worst: dict[str, list[dict[str, Any]]] = {}
    for v in variants:
        idx = np.nonzero(rows["variant"] == v)[0]
        order = idx[np.argsort(-sev[idx], kind="stable")][:5]
        lst = []
        for i in order:
            k = int(rows["flight"][i])
            u = u_all[k] if dispersed else np.zeros(0)
            ext = sorted(range(len(dispersed)), key=lambda j: -abs(u[j] - 0.5))[:3]
            lst.append({"flight": k, "severity": float(sev[i]), "pass": bool(rows["pass"][i]),
                        "reasons": str(rows["fail_reasons"][i]),
                        **{m: float(rows[m][i]) for m in KEY_METRICS},
                        "extreme_inputs": [{"name": dispersed[j],
                                            "value": float(rows[dispersed[j]][i]),
                                            "quantile": float(u[j])} for j in ext]})
        worst[v] = lst
    rep["worst"] = worst
    # paired SMC / GS
    paired: dict[str, dict[str, dict[str, float]]] = {}
    for ar in c.arithmetics:
        a, b = f"smc/{ar}", f"gs/{ar}"
        if a in variants and b in variants:
            sa = rows["variant"] == a
            sb = rows["variant"] == b
            fa, fb = rows["flight"][sa], rows["flight"][sb]
            common, ia, ib = np.intersect1d(fa, fb, return_indices=True)
            paired[ar] = {}
            for m in TRACKING + ("alpha_peak", "delta_peak"):
                xa = rows[m][sa][ia].astype(float)
                xb = rows[m][sb][ib].astype(float)
                with np.errstate(divide="ignore", invalid="ignore"):
                    r = xa / xb
                r = r[np.isfinite(r)]
                paired[ar][m] = {
                    "median_ratio": float(np.median(r)) if r.size else math.nan,
                    "p90_ratio": float(np.percentile(r, 90)) if r.size else math.nan,
                    "max_ratio": float(np.max(r)) if r.size else math.nan,
                    "smc_better_fraction": float(np.mean(xa < xb)) if common.size else math.nan}
    rep["paired"] = paired
    # sensitivity
    rep["sensitivity"] = sensitivity(c, rows, variants, dispersed, u_all)
    return rep


def sensitivity(c: Campaign, rows: dict[str, np.ndarray], variants: list[str],
                dispersed: list[str], u_all: np.ndarray) -> dict[str, Any]:
    from scipy.stats import spearmanr

    out: dict[str, Any] = {}
    if not dispersed:
        return out
    for v in variants:
        sel = rows["variant"] == v
        k = rows["flight"][sel]
        X = u_all[k]
        out[v] = {}
        for m in ("rate_err_max", "angle_err_max", "alpha_peak", "severity"):
            y = rows[m][sel].astype(float)
            ok = np.isfinite(y)
            entry: dict[str, Any] = {"spearman": {}, "rbd_fast_S1": {}}
            if ok.sum() < 4 or np.ptp(y[ok]) == 0:
                out[v][m] = entry
                continue
            for j, name in enumerate(dispersed):
                if np.ptp(X[ok, j]) == 0:
                    continue
                rho = spearmanr(X[ok, j], y[ok]).statistic
                entry["spearman"][name] = float(rho) if np.isfinite(rho) else 0.0
            if c.correlation and m in ("angle_err_max", "severity"):
                entry["rbd_fast_error"] = ("skipped: the campaign correlates inputs and "
                                           "RBD-FAST assumes independent ones; rank "
                                           "correlations are shared by correlated inputs")
            elif ok.sum() >= 64 and m in ("angle_err_max", "severity"):
                try:
                    from SALib.analyze import rbd_fast

                    prob = {"num_vars": len(dispersed), "names": dispersed,
                            "bounds": [[0.0, 1.0]] * len(dispersed)}
                    res = rbd_fast.analyze(prob, X[ok], y[ok], print_to_console=False,
                                           num_resamples=10, seed=c.seed)
                    entry["rbd_fast_S1"] = {n: float(s) for n, s in zip(dispersed, res["S1"])}
                except Exception as exc:  # noqa: BLE001 - report, never fail the report
                    entry["rbd_fast_error"] = f"{type(exc).__name__}: {exc}"
            out[v][m] = entry
    return out


def top_inputs(rep: dict[str, Any], variant: str, metric: str, n: int = 3) -> list[tuple[str,
                                                                                          float]]:
    e = rep.get("sensitivity", {}).get(variant, {}).get(metric, {})
    s = e.get("spearman", {})
    s1 = e.get("rbd_fast_S1", {})
    # rank by the larger of |rho| (monotonic effects) and S1 (any shape, e.g. |bias|)
    return sorted(s.items(), key=lambda kv: -max(abs(kv[1]), s1.get(kv[0], 0.0)))[:n]


def _f(x: float) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if x == 0:
        return "0"
    return f"{x:.3g}"


def to_markdown(c: Campaign, rep: dict[str, Any]) -> str:
    L = [f"# Monte Carlo campaign `{c.name}`", "",
         f"{rep['flights_present']} of {rep['flights']} flights, seed {rep['seed']}, "
         f"sampler {rep['sampler']}, {len(c.dispersed)} dispersed inputs; variants "
         f"{', '.join(f'{a}/{b}' for a, b in c.variants)} (every sample flown by each).", "",
         "Requirements (per flight, metric <= limit): " +
         ", ".join(f"{k} <= {v:g} {METRIC_UNITS.get(k, '')}".strip()
                   for k, v in rep["requirements"].items()) + ".", "",
         "## Pass rate", "",
         f"Rule: lower bound of the two-sided {rep['rule']['confidence']:.0%} Wilson interval "
         f">= {rep['rule']['min_pass_rate']:.1%} for "
         f"{', '.join(c.rule_applies_to)}: **{'holds' if rep['rule']['holds'] else 'FAILS'}**.",
         "", "| variant | passed | flown | pass rate | Wilson 95 % | rule |",
         "|---|---|---|---|---|---|"]
    for v, d in rep["rule"]["variants"].items():
        L.append(f"| {v} | {d['passed']} | {d['flown']} | {d['rate']:.2%} | "
                 f"[{d['wilson_low']:.2%}, {d['wilson_high']:.2%}] | "
                 f"{'holds' if d['holds'] else 'fails'}{'' if d['applies'] else ' (not judged)'} |")
    L += ["", "## Percentiles", "", "| variant | metric | p50 | p90 | p99 | max |",
          "|---|---|---|---|---|---|"]
    for v, ms in rep["percentiles"].items():
        for m, d in ms.items():
            if m in ("reject_cycles", "arith_events") and d["max"] == 0:
                continue
            L.append(f"| {v} | {m} [{METRIC_UNITS[m]}] | {_f(d['p50'])} | {_f(d['p90'])} | "
                     f"{_f(d['p99'])} | {_f(d['max'])} |")
    L += ["", "## Worst flights", "",
          "Severity = worst metric-to-limit ratio (> 1 fails). Extreme inputs: the three "
          "dispersed inputs farthest from their median (quantile in brackets).", "",
          "| variant | flight | severity | rate err max | angle err max | alpha peak | "
          "extreme inputs |", "|---|---|---|---|---|---|---|"]
    for v, lst in rep["worst"].items():
        for w in lst:
            ext = "; ".join(f"{e['name']} = {e['value']:.4g} ({e['quantile']:.3f})"
                            for e in w["extreme_inputs"])
            L.append(f"| {v} | {w['flight']} | {w['severity']:.3g} | {_f(w['rate_err_max'])} | "
                     f"{_f(w['angle_err_max'])} | {_f(w['alpha_peak'])} | {ext} |")
    if rep["paired"]:
        L += ["", "## SMC against GS, flight by flight", "",
              "Ratio SMC/GS of each metric on the same sample.", "",
              "| arithmetic | metric | median ratio | p90 ratio | max ratio | SMC better in |",
              "|---|---|---|---|---|---|"]
        for ar, ms in rep["paired"].items():
            for m, d in ms.items():
                L.append(f"| {ar} | {m} | {_f(d['median_ratio'])} | {_f(d['p90_ratio'])} | "
                         f"{_f(d['max_ratio'])} | {d['smc_better_fraction']:.1%} |")
    if rep["sensitivity"]:
        L += ["", "## What drives the key metrics", "",
              "Spearman rank correlation (rho) of the metric with each input, and the "
              "first-order Sobol index S1 estimated by RBD-FAST (SALib); top three by the "
              "larger of "
              "|rho| and S1.",
              "", "| variant | metric | input | rho | S1 |", "|---|---|---|---|---|"]
        for v, ms in rep["sensitivity"].items():
            for m, e in ms.items():
                for name, rho in top_inputs(rep, v, m):
                    s1 = e.get("rbd_fast_S1", {}).get(name)
                    L.append(f"| {v} | {m} | {name} | {rho:+.2f} | "
                             f"{_f(s1) if s1 is not None else '-'} |")
    L += ["", "Figures: `figures/envelope_*.png`, `figures/hist_*.png`, "
          "`figures/scatter_*.png`.", ""]
    return "\n".join(L)


def figures(c: Campaign, store: ResultStore, rep: dict[str, Any], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    rows = store.read_rows()
    series = store.read_series()
    req = requirements(c)
    T = None
    try:
        from harness.montecarlo.flights import shared

        T = shared(c).period_s
    except Exception:  # noqa: BLE001 - a figure without a time axis is still a figure
        T = 0.01
    for v, (flights, s) in series.items():
        if s.size == 0:
            continue
        t = np.arange(s.shape[1]) * c.series_every * T
        sel = rows["variant"] == v
        sev = severity(c, {k: a[sel] for k, a in rows.items()})
        worst_k = int(rows["flight"][sel][int(np.argmax(sev))])
        wi = int(np.nonzero(flights == worst_k)[0][0]) if np.any(flights == worst_k) else 0
        fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        for ax, j, lab in ((axes[0], 0, "q_c - q [deg/s]"), (axes[1], 1, "theta_c - theta [deg]")):
            x = s[:, :, j].astype(float)
            lo, med, hi = np.percentile(x, [0.5, 50, 99.5], axis=0)
            ax.fill_between(t, lo, hi, alpha=0.3, label="99 % band (0.5..99.5 %)")
            ax.plot(t, med, lw=1, label="median")
            ax.plot(t, x[wi], lw=0.8, color="k", label=f"worst flight {worst_k}")
            ax.set_ylabel(lab)
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=8, loc="upper right")
        axes[1].set_xlabel("flight time [s]")
        fig.suptitle(f"{c.name}: {v}, {flights.size} flights")
        p = out / f"envelope_{v.replace('/', '_')}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        written.append(p)
    for m in ("rate_err_max", "angle_err_max", "alpha_peak"):
        fig, ax = plt.subplots(figsize=(7, 4))
        for v in sorted(set(rows["variant"])):
            x = rows[m][rows["variant"] == v].astype(float)
            x = x[np.isfinite(x)]
            ax.hist(x, bins=40, alpha=0.5, label=v)
        if m in req:
            ax.axvline(req[m], color="r", ls="--", label=f"requirement {req[m]:g}")
        ax.set_xlabel(f"{m} [{METRIC_UNITS[m]}]")
        ax.set_ylabel("flights")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        p = out / f"hist_{m}.png"
        fig.tight_layout()
        fig.savefig(p, dpi=110)
        plt.close(fig)
        written.append(p)
    for v in sorted(set(rows["variant"])):
        top = top_inputs(rep, v, "severity", 3)
        if not top:
            continue
        sel = rows["variant"] == v
        fig, axes = plt.subplots(1, len(top), figsize=(4 * len(top), 3.5), squeeze=False)
        for ax, (name, rho) in zip(axes[0], top):
            ax.scatter(rows[name][sel], rows["severity"][sel] if "severity" in rows else
                       severity(c, {k: a[sel] for k, a in rows.items()}), s=4)
            ax.axhline(1.0, color="r", ls="--", lw=0.8)
            ax.set_xlabel(name)
            ax.set_title(f"rho = {rho:+.2f}", fontsize=9)
            ax.grid(alpha=0.3)
        axes[0][0].set_ylabel("severity (worst metric / limit)")
        fig.suptitle(f"{c.name}: {v}")
        fig.tight_layout()
        p = out / f"scatter_{v.replace('/', '_')}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        written.append(p)
    return written


def write_report(c: Campaign, store: ResultStore, *, with_figures: bool = True) -> dict[str, Any]:
    rep = analyse(c, store)
    (store.out / "report.json").write_text(json.dumps(rep, indent=1, default=float),
                                           encoding="utf-8")
    (store.out / "report.md").write_text(to_markdown(c, rep), encoding="utf-8")
    if with_figures:
        rep["figures"] = [str(p) for p in figures(c, store, rep, store.out / "figures")]
    return rep
