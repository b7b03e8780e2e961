"""PNG plots of a run (matplotlib, Agg backend; no display needed).

Each function takes plain arrays (times in s, cables as columns, cable i+1 in column i) and
writes one PNG, returning its path.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

_MODE_NAMES = ("position", "force", "blending")
_STATE_NAMES = ("disabled", "tensioning", "hold", "executing", "stopping", "fault")


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _grid(m: int) -> tuple[int, int]:
    cols = 2 if m > 1 else 1
    return (m + cols - 1) // cols, cols


def _save(fig, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    _plt().close(fig)
    return path


def plot_tensions(path, t_act, f_act, f_min: float, f_max: float, t_des=None, f_des=None) -> Path:
    """Desired vs actual tension per cable, with the f_min / f_max band."""
    plt = _plt()
    f_act = np.atleast_2d(np.asarray(f_act, dtype=float).T).T
    m = f_act.shape[1]
    rows, cols = _grid(m)
    fig, axes = plt.subplots(rows, cols, figsize=(11, 2.1 * rows + 0.6), sharex=True, squeeze=False)
    for i in range(rows * cols):
        ax = axes[i // cols][i % cols]
        if i >= m:
            ax.set_visible(False)
            continue
        ax.plot(t_act, f_act[:, i], lw=0.8, label="actual (load cell)")
        if f_des is not None and len(f_des):
            ax.plot(t_des, np.asarray(f_des)[:, i], lw=0.8, ls="--", label="desired")
        ax.axhline(f_min, color="r", lw=0.6, ls=":")
        if np.nanmax(f_act[:, i], initial=0.0) > 0.8 * f_max:  # show f_max only when it is approached
            ax.axhline(f_max, color="r", lw=0.6, ls=":")
        ax.set_ylabel(f"cable {i + 1} [N]")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(f"Cable tensions (dotted: f_min = {f_min:g} N)")
    fig.tight_layout()
    return _save(fig, path)


def plot_fe(path, t, fe_set, fe_act, force_mask) -> Path:
    """FE set-point vs actual following error of the cables that were force-controlled."""
    plt = _plt()
    fe_set, fe_act = np.asarray(fe_set, float), np.asarray(fe_act, float)
    mask = np.asarray(force_mask, bool)
    cables = [i for i in range(fe_set.shape[1]) if mask[:, i].any()] or list(range(fe_set.shape[1]))
    rows, cols = _grid(len(cables))
    fig, axes = plt.subplots(rows, cols, figsize=(11, 2.1 * rows + 0.6), sharex=True, squeeze=False)
    for k in range(rows * cols):
        ax = axes[k // cols][k % cols]
        if k >= len(cables):
            ax.set_visible(False)
            continue
        i = cables[k]
        ax.plot(t, fe_set[:, i], lw=0.8, label="FE set")
        ax.plot(t, fe_act[:, i], lw=0.8, label="FE actual")
        fc = np.where(mask[:, i], fe_act[:, i], np.nan)
        ax.plot(t, fc, lw=1.6, alpha=0.35, label="force-controlled")
        ax.set_ylabel(f"cable {i + 1} [counts]")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle("Following error: set-point vs actual")
    fig.tight_layout()
    return _save(fig, path)


def plot_ee(path, t_gt, xyz_gt, t_err=None, err_mm=None, xyz_des=None) -> Path:
    """EE path (top view x-z, height y over time) and position error against ground truth."""
    plt = _plt()
    xyz_gt = np.asarray(xyz_gt, float)
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    ax = axes[0]
    ax.plot(xyz_gt[:, 0], xyz_gt[:, 2], lw=0.8, label="ground truth")
    if xyz_des is not None and len(xyz_des):
        xd = np.asarray(xyz_des, float)
        ax.plot(xd[:, 0], xd[:, 2], ".", ms=1.5, label="planned")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("EE path, top view")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    axes[1].plot(t_gt, xyz_gt[:, 1], lw=0.8)
    axes[1].set_xlabel("t [s]")
    axes[1].set_ylabel("y (height) [m]")
    axes[1].set_title("EE height")
    axes[1].grid(alpha=0.3)
    ax = axes[2]
    if err_mm is not None and len(err_mm):
        ax.plot(t_err, err_mm, lw=0.8)
        ax.set_title(f"position error (max {np.nanmax(err_mm):.2f} mm)")
    else:
        ax.text(0.5, 0.5, "no planned pose to compare", ha="center", va="center", transform=ax.transAxes)
        ax.set_title("position error")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|p_plan - p_true| [mm]")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


def plot_modes(path, t, blend_h, mode, state) -> Path:
    """Blend factor h per cable (Eq. 3.9), cable modes and the controller state over time."""
    plt = _plt()
    h = np.asarray(blend_h, float)
    mode = np.asarray(mode, int)
    fig, axes = plt.subplots(3, 1, figsize=(11, 7), sharex=True,
                             gridspec_kw={"height_ratios": [2, 2, 1]})
    for i in range(h.shape[1]):
        axes[0].plot(t, h[:, i], lw=0.9, label=f"{i + 1}")
    axes[0].set_ylabel("h [-]")
    axes[0].set_ylim(-0.05, 1.05)
    axes[0].legend(ncol=h.shape[1], fontsize=7, title="cable", title_fontsize=7, loc="upper right")
    axes[0].grid(alpha=0.3)
    if mode.size and len(t):
        from matplotlib.patches import Patch

        t = np.asarray(t, float)
        dt = np.median(np.diff(t)) if len(t) > 1 else 1.0
        edges = np.append(t, t[-1] + dt)
        cmap = plt.get_cmap("viridis", 3)
        axes[1].pcolormesh(edges, np.arange(mode.shape[1] + 1) + 0.5, mode.T, cmap=cmap, vmin=-0.5, vmax=2.5,
                           shading="flat")
        axes[1].legend(handles=[Patch(color=cmap(k), label=n) for k, n in enumerate(_MODE_NAMES)],
                       fontsize=7, ncol=3, loc="upper right")
    axes[1].set_ylabel("cable")
    axes[2].step(t, state, where="post", lw=0.9)
    axes[2].set_yticks(range(len(_STATE_NAMES)), _STATE_NAMES, fontsize=7)
    axes[2].set_xlabel("t [s]")
    axes[2].grid(alpha=0.3)
    fig.suptitle("Hybrid control: blend factor h, cable modes, controller state")
    fig.tight_layout()
    return _save(fig, path)


def pick_cycles(plan_id, state, executing_state: int) -> list[tuple[int, np.ndarray]]:
    """The pick cycles of a run's controller status rows (in tick order): (plan id, row indices) per
    executed plan, from its first row in ``executing_state`` through its last row; plans in the
    order they started. A plan with no executing row is no cycle."""
    pid = np.asarray(plan_id, np.int64)
    executing = np.asarray(state) == executing_state
    out = []
    for p in np.unique(pid[executing & (pid != 0)]):
        rows = np.flatnonzero(pid == p)
        start = rows[np.argmax(executing[rows])]           # its first EXECUTING row
        out.append((int(p), rows[rows >= start]))
    return sorted(out, key=lambda c: int(c[1][0]))


def plot_fe_cycles(path, t, fe_set, fe_act, force_mask, cycles: list[tuple[int, np.ndarray]]) -> Path:
    """FE set-point vs actual of the force-controlled cables, one panel per cable, every pick cycle
    overlaid on a time axis from its EXECUTING start (colour: cycle order); shaded where the cable
    was force-controlled in any cycle. ``cycles``: pick_cycles' output, rows of t / fe_* / mask."""
    plt = _plt()
    t = np.asarray(t, float)
    fe_set, fe_act = np.asarray(fe_set, float), np.asarray(fe_act, float)
    mask = np.asarray(force_mask, bool)
    cables = [i for i in range(fe_set.shape[1]) if any(mask[rows, i].any() for _p, rows in cycles)]
    if not cables:
        raise ValueError("no cable was force-controlled in a pick cycle")
    rows_n, cols = _grid(len(cables))
    fig, axes = plt.subplots(rows_n, cols, figsize=(11, 2.4 * rows_n + 0.8), sharex=True, squeeze=False)
    cmap = plt.get_cmap("viridis")
    for k in range(rows_n * cols):
        ax = axes[k // cols][k % cols]
        if k >= len(cables):
            ax.set_visible(False)
            continue
        i = cables[k]
        err, n, span = [], 0, [np.inf, -np.inf]
        for c, (_pid, rows) in enumerate(cycles):
            fc = mask[rows, i]
            if not fc.any():
                continue
            n += 1
            tc = t[rows] - t[rows[0]]
            colour = cmap(c / max(len(cycles) - 1, 1))
            ax.plot(tc, fe_set[rows, i], lw=0.8, ls="--", color=colour)
            ax.plot(tc, fe_act[rows, i], lw=0.8, color=colour)
            span = [min(span[0], tc[fc].min()), max(span[1], tc[fc].max())]
            d = (fe_act[rows, i] - fe_set[rows, i])[fc]
            err.append(d[np.isfinite(d)])
        ax.axvspan(*span, color="0.85", zorder=0)
        e = np.concatenate(err) if err else np.zeros(0)
        stats = f"|act - set| rms {np.sqrt(np.mean(e ** 2)):.0f}, max {np.abs(e).max():.0f}" if e.size else "no FE"
        ax.set_title(f"cable {i + 1}: {n} cycles; {stats} counts (force-controlled)", fontsize=8)
        ax.set_ylabel("FE [counts]")
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t from the cycle's EXECUTING start [s]")
    fig.suptitle(f"Following error per pick cycle ({len(cycles)} cycles overlaid; dashed: FE set, solid: FE "
                 "actual; colour: first (dark) to last (light); grey: force-controlled)", fontsize=9)
    fig.tight_layout()
    return _save(fig, path)
