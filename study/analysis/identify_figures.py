"""Figures of the identification (001 Figs. 12, 14-17): ellipses, force fit, stiffness along paths."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from study.subjects.truth import principal_stiffness  # noqa: E402
from study.tasks import identification as ident  # noqa: E402
from study.tasks import identification_series as series  # noqa: E402

REACTION_DELAY_S = 0.1
"""The reaction time 001 Fig. 14 delays the seed model's prediction by [s]."""


def _stiffness(row: pd.Series, suffix: str = "") -> np.ndarray:
    return np.array(
        [[row[f"k_xx{suffix}_n_per_m"], row[f"k_xy{suffix}_n_per_m"]],
         [row[f"k_yx{suffix}_n_per_m"], row[f"k_yy{suffix}_n_per_m"]]]
    )  # fmt: skip


def _ellipse(K: np.ndarray, scale_m_per_n_per_m: float) -> np.ndarray:
    """Points (2, n) of the ellipse of the symmetric part of K, semi-axes = eigenvalues x scale."""
    S = 0.5 * (K + K.T)
    w, V = np.linalg.eigh(S)
    t = np.linspace(0.0, 2.0 * math.pi, 181)
    return V @ (np.maximum(w, 0.0)[:, None] * scale_m_per_n_per_m * np.vstack([np.cos(t), np.sin(t)]))


FIG12_LIMITS_M = ((0.70, 1.20), (-0.09, 0.29))
"""Axes of Fig. 12 when every posture is one of 001 Table 2 (all five fit, whichever are drawn) [m]."""
FIG12_SEMI_AXIS_M = 0.04
"""Length the largest principal stiffness of the figure is drawn with [m] (the postures are 0.1 m apart)."""


def _scale_bar_n_per_m(kmax_n_per_m: float) -> float:
    """A round stiffness (1, 2 or 5 x 10^k N/m) near half the largest, for the scale bar."""
    target = max(kmax_n_per_m, 1.0) / 2.0
    exp = 10.0 ** math.floor(math.log10(target))
    return max(m * exp for m in (1.0, 2.0, 5.0) if m * exp <= target)


def figure12(results: pd.DataFrame, subject: str, sigma: float, path: Path) -> Path:
    """Stiffness ellipses of one subject at each posture (001 Fig. 12): the symmetric part of the
    identified K, semi-axes proportional to its eigenvalues along its eigenvectors, centred on the
    handle's position; dashed: the subject's true arm when the results carry it. Each posture is
    labelled above its ellipse, its principal stiffnesses, major-axis angle and pulse count below;
    a scale bar gives the N/m per metre of the drawing."""
    rows = results[(results["subject"] == subject) & np.isclose(results["sigma"].astype(float), sigma)]
    if rows.empty:
        raise ValueError(f"no test of subject {subject} at sigma {sigma:g}")
    kmax = max(principal_stiffness(_stiffness(r))[0] for _, r in rows.iterrows())
    scale = FIG12_SEMI_AXIS_M / max(kmax, 1.0)  # [m per N/m]
    fig, ax = plt.subplots(figsize=(7.5, 6.5))
    has_truth = "k_xx_true_n_per_m" in rows and bool(np.isfinite(rows["k_xx_true_n_per_m"]).any())
    for i, (_, r) in enumerate(rows.iterrows()):
        c = np.array([float(r["x0_m"]), float(r["y0_m"])])
        e = _ellipse(_stiffness(r), scale)
        ax.plot(c[0] + e[0], c[1] + e[1], "C0-", lw=1.6, label="identified" if i == 0 else None)
        top, bottom = float(e[1].max()), float(e[1].min())
        if has_truth and np.isfinite(r["k_xx_true_n_per_m"]):
            et = _ellipse(_stiffness(r, "_true"), scale)
            ax.plot(c[0] + et[0], c[1] + et[1], "k--", lw=1.0, label="true arm" if i == 0 else None)
            top, bottom = max(top, float(et[1].max())), min(bottom, float(et[1].min()))
        ax.plot(*c, "k+", ms=6, label="handle position" if i == 0 else None)
        k1, k2, ang = principal_stiffness(_stiffness(r))
        ax.annotate(str(r["posture"]), (float(c[0]), float(c[1]) + top + 0.006), ha="center",
                    va="bottom", fontsize=9, fontweight="bold")  # fmt: skip
        ax.annotate(
            f"{k1:.0f} / {k2:.0f} N/m, {ang:.0f}\u00b0\n{int(r['pulses'])} pulses",
            (float(c[0]), float(c[1]) + bottom - 0.006),
            ha="center",
            va="top",
            fontsize=7.5,
        )
    xy = rows[["x0_m", "y0_m"]].to_numpy(dtype=float)
    table2 = all(str(p) in ("P1", "P2", "P3", "P4", "P5") for p in rows["posture"])
    if table2:
        (x_lo, x_hi), (y_lo, y_hi) = FIG12_LIMITS_M
    else:
        pad = 2.5 * FIG12_SEMI_AXIS_M
        x_lo, x_hi = float(xy[:, 0].min()) - pad, float(xy[:, 0].max()) + pad
        y_lo, y_hi = float(xy[:, 1].min()) - pad, float(xy[:, 1].max()) + pad
    ax.set_xlim(x_lo, x_hi)
    ax.set_ylim(y_lo, y_hi)
    bar = _scale_bar_n_per_m(kmax)
    bx, by = x_lo + 0.05 * (x_hi - x_lo), y_lo + 0.05 * (y_hi - y_lo)
    ax.plot([bx, bx + bar * scale], [by, by], "k-", lw=2.5)
    ax.annotate(f"{bar:g} N/m", (bx + 0.5 * bar * scale, by + 0.006), ha="center", va="bottom", fontsize=8)
    ax.set_xlabel("x, robot base frame [m]")
    ax.set_ylabel("y, robot base frame [m]")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title(f"Stiffness ellipses, subject {subject}, \u03c3 = {sigma:g} (001 Fig. 12)", fontsize=10)
    estimator = str(rows["estimator"].iloc[0]) if "estimator" in rows else "?"
    caption = (
        f"Symmetric part of K ({estimator} estimator): semi-axes = principal stiffnesses along its "
        f"eigenvectors, drawn {1e3 * scale * 100:.1f} mm per 100 N/m; labels: major / minor "
        f"stiffness, angle of the major axis from x. n = {len(rows)} tests, "
        f"{int(rows['pulses'].sum())} pulses (x and y trapezoids)"
        + ("; dashed: the subject's true arm (from its model's parameters)." if has_truth else ".")
    )
    fig.text(0.5, 0.01, textwrap.fill(caption, 105), ha="center", va="bottom", fontsize=8)
    fig.tight_layout(rect=(0.0, 0.08, 1.0, 1.0))
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _predicted_seed(
    row: pd.Series, F: np.ndarray, q: np.ndarray, v: np.ndarray, a: np.ndarray, dt: float
) -> np.ndarray:
    """M q'' + D q' + K q of the row's estimate, delayed by `REACTION_DELAY_S` as in 001 Fig. 14."""
    K = _stiffness(row)
    D = np.array([[row["d_xx_ns_per_m"], row["d_xy_ns_per_m"]], [row["d_yx_ns_per_m"], row["d_yy_ns_per_m"]]])
    M = np.diag([row["m_xx_kg"], row["m_yy_kg"]])
    f = a @ M.T + v @ D.T + q @ K.T
    n = int(round(REACTION_DELAY_S / dt))
    return np.vstack([np.zeros((n, 2)), f[: len(f) - n]]) if n > 0 else f


def _predicted_series(row: pd.Series, q: np.ndarray, v: np.ndarray, dt: float) -> np.ndarray:
    K = _stiffness(row)
    D = np.array([[row["d_xx_ns_per_m"], row["d_xy_ns_per_m"]], [row["d_yx_ns_per_m"], row["d_yy_ns_per_m"]]])
    data = series.PulseData(q_m=q[None], v_m_s=v[None], force_n=np.zeros((1, *q.shape)), dt_s=dt)
    out = series.simulate_force(
        data, K, D, float(row["m_xx_kg"]), float(row["grip_stiffness_n_per_m"]),
        float(row["grip_damping_ns_per_m"]), float(row["reflex_fraction"]), float(row["reflex_delay_s"]),
    )  # fmt: skip
    return out[0]


def figure14(
    row: pd.Series, frame: pd.DataFrame, onsets: list[tuple[float, int]], window_s: float, path: Path
) -> Path:
    """Measured force of every pulse of one test against the identified model's prediction
    (001 Fig. 14): the series model (grip, its own fitted delay) for a series estimate, else the
    seed's M-D-K delayed by the 100 ms reaction time. Left: x pulses, F_x; right: y pulses, F_y."""
    dt = float(np.median(np.diff(frame["t_s"].to_numpy())))
    fig, axes = plt.subplots(1, 2, figsize=(10.0, 4.0), sharey=False)
    counts = [0, 0]
    has_series = "grip_stiffness_n_per_m" in row and np.isfinite(row.get("grip_stiffness_n_per_m", math.nan))
    for t0, axis in onsets:
        F, q, v, a = ident.pulse_window(frame, t0, window_s=window_s)
        t = np.arange(len(F)) * dt
        ax = axes[axis]
        ax.plot(t, F[:, axis], color="0.6", lw=0.8, label="measured" if counts[axis] == 0 else None)
        first = counts[axis] == 0
        if has_series:
            ax.plot(t, _predicted_series(row, q, v, dt)[:, axis], "C0-", lw=1.0,
                    label="series model (grip, fitted delay)" if first else None)  # fmt: skip
        else:
            ax.plot(t, _predicted_seed(row, F, q, v, a, dt)[:, axis], "C1--", lw=1.0,
                    label="M-D-K model, 100 ms delay" if first else None)  # fmt: skip
        counts[axis] += 1
    for i, ax in enumerate(axes):
        name = ident.AXES[i]
        ax.set_xlabel("time from the pulse onset [s]")
        ax.set_ylabel(f"F_{name} opposed by the hand [N]")
        ax.set_title(f"{name} pulses (n = {counts[i]})", fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(
        f"Predicted vs measured force, subject {row['subject']}, posture {row['posture']}, "
        f"sigma {float(row['sigma']):g}, estimator {row['estimator']} (001 Fig. 14)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def figure_paths(results: pd.DataFrame, fits: pd.DataFrame, path: Path) -> Path:
    """Stiffness against position along the linear paths (001 Figs. 15 and 16): K_xx (F_x) and
    K_yy (F_y) of every subject at sigma 0 (markers) and the Table 4 quadratic of their mean (line)."""
    from study.analysis.identify import PATHS, TABLE2_M

    s0 = results[np.isclose(results["sigma"].astype(float), 0.0)]
    fig, axes = plt.subplots(2, 2, figsize=(9.0, 7.0))
    for j, (name, (postures, axis)) in enumerate(PATHS.items()):
        for i, (force, col) in enumerate((("Fx", "k_xx_n_per_m"), ("Fy", "k_yy_n_per_m"))):
            ax = axes[i, j]
            rows = s0[s0["posture"].isin(postures)]
            for subject, g in rows.groupby("subject"):
                c = [TABLE2_M[p][axis] for p in g["posture"]]
                ax.plot(c, g[col], "o", label=f"subject {subject}")
            fit = fits[(fits["path"] == name) & (fits["force"] == force)] if not fits.empty else fits
            if not fit.empty:
                f = fit.iloc[0]
                lo, hi = TABLE2_M[postures[0]][axis], TABLE2_M[postures[-1]][axis]
                cc = np.linspace(lo, hi, 50)
                ax.plot(cc, (f["b1_n_per_m3"] * cc + f["b2_n_per_m2"]) * cc + f["b3_n_per_m"], "k-",
                        label="quadratic of the mean (Table 4)")  # fmt: skip
            ax.set_xlabel(f"{'xy'[axis]} [m] (robot frame), path {'-'.join(postures)}")
            ax.set_ylabel(f"K_{col[2:4]} [N/m] ({force})")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7)
    n = int(s0["subject"].nunique())
    fig.suptitle(
        f"Stiffness along the linear paths, sigma 0, n = {n} subjects (001 Figs. 15-16)", fontsize=10
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def figure17(circle: pd.DataFrame, path: Path) -> Path:
    """Stiffness along the circular path (001 Fig. 17): K_xx (F_x) and K_yy (F_y) of the combined
    Table 4 model (`study.analysis.identify.circle_stiffness`) against the angle around P3, sigma 0
    black and sigma 1 gray as in 001."""
    fig, axes = plt.subplots(2, 1, figsize=(7.0, 6.5), sharex=True)
    theta = circle["theta_deg"].to_numpy()
    for ax, (force, col) in zip(axes, (("F_x", "k_xx"), ("F_y", "k_yy")), strict=True):
        ax.plot(theta, circle[f"{col}_sigma0_n_per_m"], "k-", label="sigma = 0")
        ax.plot(theta, circle[f"{col}_sigma1_n_per_m"], "-", color="0.6", label="sigma = 1")
        for name, at in (("P4", 90.0), ("P2", 270.0)):
            ax.axvline(at, color="0.85", lw=0.8)
            ax.text(at, ax.get_ylim()[1], name, fontsize=7, ha="center", va="top")
        ax.set_ylabel(f"K_{col[2:]} [N/m] ({force})")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    axes[-1].set_xlabel("angle around P3 [deg] (0: +x, counter-clockwise)")
    axes[-1].set_xticks(np.arange(0.0, 361.0, 45.0))
    r = float(circle["radius_m"].iloc[0])
    n = int(circle["subjects"].iloc[0])
    caption = (
        f"Stiffness along the circle of radius {r:.2f} m around P3, n = {n} subject{'s' * (n != 1)} "
        "(001 Fig. 17): "
        "K(x, y) = K_135(x) + K_234(y) - K(P3) from the Table 4 quadratics of both paths; sigma 1 "
        "adds a."
    )
    fig.suptitle("\n".join(textwrap.wrap(caption, 95)), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
