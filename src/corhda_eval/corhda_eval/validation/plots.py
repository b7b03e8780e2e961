"""The PNGs of docs/validation/ (matplotlib, Agg), one function per figure, from a suite's results."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from corhda_eval.closed_loop import LoopRecord
from corhda_eval.validation.scenarios import KIND_LABEL


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    _plt().close(fig)
    return path


def plot_paths_id2(paths: Mapping[str, Any], thesis: Mapping[str, Any], path: Path) -> Path:
    plt = _plt()
    tests = list(paths)
    x = np.arange(len(tests))
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.4), sharey=False)
    panels = ((axes[0], "id2", "max id2 on FC cables [%]"), (axes[1], "id3", "max id3 [%] (time < 20 N)"))
    for ax, metric, lab in panels:
        for kind, col in (("hce", "C0"), ("ikc", "C3")):
            ours, th = [], []
            for t in tests:
                s = paths[t].get(kind)
                tt = thesis["corhda_tests"][t]
                fc = np.zeros(8, bool)
                fc[np.asarray(tt["fc_cables"]) - 1] = True
                key = f"{metric}_{'hc' if kind == 'hce' else 'ik'}"
                th.append(max(np.asarray(tt[key])[fc]) if metric == "id2" else max(tt[key]))
                if s is None:
                    ours.append(np.nan)
                else:
                    vals = s.id2 if metric == "id2" else s.id3
                    ours.append(s.max_over(vals, fc) if metric == "id2" else float(np.nanmax(vals)))
            ax.plot(x, ours, "o-", color=col, label=f"{KIND_LABEL[kind]} (sim)")
            ax.plot(x, th, "s--", color=col, mfc="none", label=f"{KIND_LABEL[kind]} (thesis)")
        ax.set_xticks(x, tests, fontsize=7)
        ax.set_xlabel("test (Table 5.16)")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    return _save(fig, path)


def plot_path_tensions(rec_h: LoopRecord, rec_i: LoopRecord, test: str, cables: Sequence[int], path: Path) -> Path:
    plt = _plt()
    fig, axes = plt.subplots(len(cables) // 2, 2, figsize=(10, 1.7 * len(cables) // 2 + 0.6), sharex=True,
                             squeeze=False)
    for k, c in enumerate(cables):
        ax = axes[k // 2][k % 2]
        for rec, lab, col in ((rec_h, "HC-e", "C0"), (rec_i, "IKC", "C3")):
            w = rec.window("plan")
            t = np.arange(w.sum()) * rec.period_s
            ax.plot(t, rec.f_true[w, c - 1], lw=0.8, color=col, label=lab)
            if lab == "HC-e":
                ax.plot(t, rec.f_des[w, c - 1], lw=0.8, ls="--", color="k", label="desired (FD)")
                fc = rec.fc[w, c - 1]
                ax.fill_between(t, 0, 5, where=fc, color="C2", alpha=0.4, lw=0, label="FC (HC-e)")
        ax.axhline(20.0, color="r", lw=0.6, ls=":")
        ax.set_ylabel(f"cable {c} [N]")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=6, ncol=2)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(f"test {test}: true tensions (dotted: f_min = 20 N)", fontsize=9)
    return _save(fig, path)


def plot_bench(bench: Mapping[str, Any], path: Path) -> Path | None:
    const = bench.get("constant", {})
    if not const:
        return None
    f0 = sorted({k[0] for k in const})[0]
    T0 = sorted({k[2] for k in const})[0]
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 3))
    for kind, col in (("hce", "C0"), ("hce_nofriction", "C1")):
        r = const.get((f0, kind, T0))
        if r is None:
            continue
        rec = r["record"]
        w = rec.window("plan")
        t = np.arange(w.sum()) * rec.period_s
        ax.plot(t, rec.f_true[w, 1], lw=0.8, color=col, label=f"{KIND_LABEL[kind]}: lower cable")
    ax.axhline(f0, color="k", ls="--", lw=0.8, label="desired")
    ax.set_xlabel("t [s] (dwell, Up, dwell, Dw, dwell)")
    ax.set_ylabel("force [N]")
    ax.set_title(f"two-winch bench, {f0:g} N, 1 m in T = {T0:g} s", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, path)


def plot_limits(limits: Mapping[str, Any], demo: Mapping[str, Any] | None, path: Path) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.3))
    runs = limits["runs"]
    for j, kind in enumerate(sorted({k for _, k in runs})):
        ts = sorted(T for (T, k) in runs if k == kind)
        ax.plot([60.0 / T for T in ts], [runs[(T, kind)].min_true.min() for T in ts], "o-", color=f"C{j}",
                label=f"{KIND_LABEL[kind]}, benchmark path")
    if demo:
        ts = sorted(demo["sweep"])
        ax.plot([60.0 / T for T in ts], [demo["sweep"][T].min_true.min() for T in ts], "^--", color="C0",
                mfc="none", label="HC-e, live-demo picks")
    ax.axhline(limits["f_limit_n"], color="r", ls=":", lw=0.8)
    ax.set_xlabel("picks per minute")
    ax.set_ylabel("min true tension, any cable [N]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, path)


def plot_demo_fault(trace: Mapping[str, Any], cable: int, path: Path) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.2))
    t = trace["t_ms"]
    ax.plot(t, trace["f_true"], label="true tension", color="C0")
    ax.plot(t, trace["f_est"], label="FE-based estimate (stop input)", color="C3")
    ax.plot(t, trace["f_des"], "--", color="k", lw=0.8, label="desired")
    ax.axhline(5.0, color="r", ls=":", lw=0.8)
    ax.set_xlabel("time into the first plan [ms]")
    ax.set_ylabel(f"cable {cable + 1} [N]")
    ax2 = ax.twinx()
    ax2.plot(t, trace["a_plan"], color="C2", lw=0.8, alpha=0.6)
    ax2.set_ylabel("planned cable accel [m/s^2]", color="C2")
    ax.legend(fontsize=7, loc="lower left")
    ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_accuracy(acc: Mapping[str, Any], path: Path) -> Path:
    plt = _plt()
    kinds = [k for k in ("hce", "ikc") if k in acc]
    fig, axes = plt.subplots(1, len(kinds), figsize=(5 * len(kinds), 3.6), squeeze=False)
    pts = acc["points"]
    for ax, kind in zip(axes[0], kinds, strict=True):
        e = acc[kind]["err_point_mm"]
        q = ax.quiver(pts[:, 0], pts[:, 2], e[:, 0], e[:, 2], np.linalg.norm(e, axis=1), cmap="viridis",
                      scale=40, scale_units="width")
        ax.set_title(f"{KIND_LABEL[kind]}: P error in x-z (colour |e| mm)", fontsize=8)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("z [m]")
        fig.colorbar(q, ax=ax)
    return _save(fig, path)


def plot_sensitivity(sens: Mapping[str, Any], path: Path) -> Path:
    plt = _plt()
    params = sens["parameters"]
    fig, axes = plt.subplots(2, len(params), figsize=(2.4 * len(params) + 0.5, 4.6), squeeze=False)
    for j, p in enumerate(params):
        for t, mk in zip(sens["tests"], ("o", "s", "^"), strict=False):
            for kind, col in (("hce", "C0"), ("ikc", "C3")):
                vals = [v for v in p["values"] if (p["kind"], float(v), t, kind) in sens["runs"]]
                runs = [sens["runs"][(p["kind"], float(v), t, kind)] for v in vals]
                if not runs:
                    continue
                axes[0][j].plot(vals, [r.max_over(r.id2, r.fc) for r in runs], mk + "-", color=col, ms=3,
                                label=f"{KIND_LABEL[kind]} {t}")
                axes[1][j].plot(vals, [r.min_true.min() for r in runs], mk + "-", color=col, ms=3)
        for i in (0, 1):
            axes[i][j].axvline(float(p["model"]), color="k", ls=":", lw=0.7)
            axes[i][j].grid(alpha=0.3)
        axes[1][j].set_xlabel(p["name"], fontsize=7)
        axes[1][j].axhline(20.0, color="r", ls=":", lw=0.6)
    axes[0][0].set_ylabel("max FC id2 [%]")
    axes[1][0].set_ylabel("min true tension [N]")
    axes[0][0].legend(fontsize=6)
    return _save(fig, path)


def plot_max_dynamics(rec: LoopRecord, path: Path) -> Path:
    plt = _plt()
    w = rec.window("plan")
    fc = np.flatnonzero(rec.fc_cables(w))
    pc = [i for i in (2, 4) if i not in fc]
    cables = list(fc[:2]) + pc[:2]
    fig, axes = plt.subplots(len(cables), 1, figsize=(8, 1.6 * len(cables) + 0.5), sharex=True, squeeze=False)
    t = np.arange(w.sum()) * rec.period_s
    for ax, c in zip(axes[:, 0], cables, strict=True):
        ax.plot(t, rec.tau_des[w, c], "--", color="k", lw=0.8, label="desired torque (Eq. 3.1)")
        ax.plot(t, rec.tau_meas[w, c], color="C0", lw=0.7, label="measured torque")
        ax.set_ylabel(f"{c + 1} {'FC' if c in fc else 'PC'} [N m]", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    axes[-1, 0].set_xlabel("t [s]")
    return _save(fig, path)
