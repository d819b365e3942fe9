"""Figures 2, 3 and 9 of seed 000 from a region table (`study.stability.region.region_table`).

* Fig. 2: minimum and maximum allowed damping D per inertia scale alpha (the D range where the
  measured alpha_min(D) is at or below alpha), with the measured brackets and the seed's reading
  (any D in [5, 60] stable above alpha = 0.25, none below about 0.1).
* Fig. 3: the region in (D, T = lambda / D), lambda the desired mass at alpha_min along the axis,
  with the minimum-constant-mass curve T = lambda* / D (000: lambda* = 0.764 kg).
* Fig. 9: one panel per axis in (D, T) with the seed's constant-mass curves
  Lambda_d = diag(0.0328, 0.0548, 0.8138) kg (near the frontier) and diag(0.0492, 0.0822, 1.2207) kg
  (safely inside), Section VII-A.

Every caption states n (the probe trials and the dampings behind the curve).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from study.stability.region_tables import damping_bounds, min_constant_mass  # noqa: E402

SEED_ALL_D_ALPHA = 0.25
"""000 Section V: any D in [5, 60] N s/m is stable for alpha above this."""
SEED_NO_D_ALPHA = 0.1
"""000 Section V: below this alpha the robot vibrates for any D."""
SEED_MIN_MASS_KG = 0.764
"""000 Fig. 3: the minimum constant mass inside the stability region [kg]."""
SEED_FIG9_LOW_KG = {"x": 0.0328, "y": 0.0548, "z": 0.8138}
"""000 Fig. 9, continuous curves: constant inertia close to the frontiers [kg]."""
SEED_FIG9_SAFE_KG = {"x": 0.0492, "y": 0.0822, "z": 1.2207}
"""000 Fig. 9, dashed curves: constant inertia safely within the regions [kg]."""
COLORS = {"x": "tab:red", "y": "tab:green", "z": "tab:blue"}


@dataclass(frozen=True)
class Figure:
    """A figure file and its caption."""

    path: Path
    caption: str


def _n(table: pd.DataFrame) -> str:
    return f"n = {int(table['evaluations'].sum())} probe trials over {len(table)} (axis, D) searches"


def _where(table: pd.DataFrame) -> str:
    first = table.iloc[0]
    off = first["hardware_off"]
    return f"q0 = [{first['q0_deg']}] deg, {first['mass_mode']} mass" + (
        "" if off == "none" else f", hardware off: {off}"
    )


def figure_2(table: pd.DataFrame, out: Path, ranges: pd.DataFrame | None = None) -> Figure:
    """Fig. 2 of 000: minimum (solid) and maximum (dotted) allowed D per alpha, per axis; with
    ``ranges`` (`study.stability.region.RANGE_COLUMNS`) also the bounds bisected on D."""
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    alphas = np.linspace(0.005, 1.0, 400)
    for axis in sorted(table["axis"].unique()):
        bounds = damping_bounds(table, axis, alphas)
        c = COLORS.get(axis, "k")
        ax.plot(bounds["alpha"], bounds["d_min_ns_per_m"], "-", color=c, label=f"{axis}: minimum D")
        ax.plot(bounds["alpha"], bounds["d_max_ns_per_m"], ":", color=c, lw=2, label=f"{axis}: maximum D")
        t = table[table["axis"] == axis]
        lo = t["alpha_unstable"].fillna(t["alpha_min"])
        hi = t["alpha_min"].fillna(1.0)
        ax.errorbar(
            (lo + hi) / 2, t["damping_ns_per_m"], xerr=(hi - lo) / 2, fmt="o", ms=3, color=c, capsize=2,
            label=f"{axis}: bracket (alpha unstable, alpha_min]",
        )  # fmt: skip
        if ranges is not None and (ranges["axis"] == axis).any():
            r = ranges[ranges["axis"] == axis]
            ax.plot(
                r["alpha"],
                r["d_min_ns_per_m"],
                "^",
                color=c,
                ms=6,
                mfc="none",
                label=f"{axis}: D_min bisected",
            )
            ax.plot(
                r["alpha"],
                r["d_max_ns_per_m"],
                "v",
                color=c,
                ms=6,
                mfc="none",
                label=f"{axis}: D_max bisected",
            )
    ax.axvline(SEED_ALL_D_ALPHA, color="0.5", ls="--", lw=1, label="000: every D stable above 0.25")
    ax.axvline(SEED_NO_D_ALPHA, color="0.5", ls="-.", lw=1, label="000: no D stable below 0.1")
    ax.set_xlabel("inertia scale factor alpha (lambda = alpha lambda_bar) [-]")
    ax.set_ylabel("damping D [N s/m]")
    ax.set_xlim(0.0, 1.0)
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title("Allowed damping per alpha (000 Fig. 2)")
    path = _save(fig, out / "fig2_damping_bounds.png")
    caption = (
        "Minimum (solid) and maximum (dotted) damping D with a stable probe, per alpha, from the smallest "
        "stable alpha at each measured D (linear between them)"
        + (
            ""
            if ranges is None
            else f"; triangles: bisected on D at fixed alpha ({int(ranges['evaluations'].sum())} trials)"
        )
        + f"; {_where(table)}; {_n(table)}."
    )
    return Figure(path, caption)


def figure_3(table: pd.DataFrame, out: Path) -> Figure:
    """Fig. 3 of 000: the region in (D, T) with the minimum-constant-mass curve."""
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    d_all = np.linspace(table["damping_ns_per_m"].min(), table["damping_ns_per_m"].max(), 200)
    top = 1.5 * float(np.nanmax([table["time_constant_s"].max(), SEED_MIN_MASS_KG / d_all[0]]))
    texts = []
    for axis in sorted(table["axis"].unique()):
        c = COLORS.get(axis, "k")
        _frontier(ax, table[table["axis"] == axis], c, top, f"{axis}: ")
        lam = min_constant_mass(table, axis)
        if np.isfinite(lam):
            ax.plot(d_all, lam / d_all, "--", color=c, label=f"{axis}: minimum constant mass {lam:.3f} kg")
            texts.append(f"{axis} {lam:.3f} kg")
    ax.plot(
        d_all, SEED_MIN_MASS_KG / d_all, ":", color="0.4", label=f"000: {SEED_MIN_MASS_KG} kg (its robot)"
    )
    ax.set_yscale("log")
    ax.set_ylim(_bottom(table), top)
    ax.set_xlabel("damping D [N s/m]")
    ax.set_ylabel("time constant T = lambda / D [s]")
    ax.legend(fontsize=7)
    ax.set_title("Stability region in (D, T) (000 Fig. 3)")
    path = _save(fig, out / "fig3_region_T_D.png")
    caption = (
        "Smallest stable T = lambda(alpha_min) / D per D (solid; stable above, shaded; dotted: the largest "
        "unstable alpha tested), and the minimum constant mass whose T = lambda / D stays in the region "
        f"at every measured D ({', '.join(texts) or 'none'}; 000: {SEED_MIN_MASS_KG} kg on its robot); "
        f"{_where(table)}; {_n(table)}."
    )
    return Figure(path, caption)


def _bottom(t: pd.DataFrame) -> float | None:
    """Lower limit of a T axis: below the unstable end of every bracket (None: no finite T)."""
    low = (t["time_constant_s"] * t["alpha_unstable"].fillna(t["alpha_min"]) / t["alpha_min"]).min()
    return 0.7 * float(low) if np.isfinite(low) else None


def _frontier(ax: plt.Axes, t: pd.DataFrame, color: str, top: float, prefix: str = "") -> None:
    """T at alpha_min (solid, the stable side shaded up to ``top``) and at the unstable end."""
    t = t.sort_values("damping_ns_per_m")
    d, T = t["damping_ns_per_m"], t["time_constant_s"]
    ax.plot(d, T, "o-", color=color, label=f"{prefix}frontier T_min(D)")
    ax.plot(d, T * t["alpha_unstable"] / t["alpha_min"], ":", color=color, lw=1)
    ax.fill_between(d, T, top, color=color, alpha=0.08)


def figure_9(table: pd.DataFrame, out: Path) -> Figure:
    """Fig. 9 of 000: per-axis regions in (D, T) with the seed's constant-mass curves."""
    axes = sorted(table["axis"].unique())
    fig, panels = plt.subplots(1, len(axes), figsize=(4.0 * len(axes), 3.8), squeeze=False)
    d_all = np.linspace(table["damping_ns_per_m"].min(), table["damping_ns_per_m"].max(), 200)
    for ax, axis in zip(panels[0], axes, strict=True):
        t = table[table["axis"] == axis]
        c = COLORS.get(axis, "k")
        top = 1.5 * float(np.nanmax([t["time_constant_s"].max(), SEED_FIG9_SAFE_KG[axis] / d_all[0]]))
        _frontier(ax, t, c, top)
        ax.plot(d_all, SEED_FIG9_LOW_KG[axis] / d_all, "k-", lw=1, label=f"000: {SEED_FIG9_LOW_KG[axis]} kg")
        ax.plot(
            d_all, SEED_FIG9_SAFE_KG[axis] / d_all, "k--", lw=1, label=f"000: {SEED_FIG9_SAFE_KG[axis]} kg"
        )
        ax.set_yscale("log")
        ax.set_ylim(_bottom(t), top)
        ax.set_xlabel("damping D [N s/m]")
        ax.set_ylabel(f"T = lambda_{axis} / D [s]")
        ax.set_title(f"axis {axis} (natural mass {t['natural_mass_kg'].iloc[0]:.3f} kg)", fontsize=9)
        ax.legend(fontsize=7)
    fig.suptitle("Stability regions per Cartesian axis (000 Fig. 9)", fontsize=10)
    path = _save(fig, out / "fig9_axes.png")
    caption = (
        "Per axis, the smallest stable T = lambda_axis(alpha_min) / D (solid; stable above, shaded; dotted: "
        "the largest unstable alpha tested), with 000's "
        "constant-mass curves diag(0.0328, 0.0548, 0.8138) kg (solid, near its frontiers) and "
        f"diag(0.0492, 0.0822, 1.2207) kg (dashed, inside); {_where(table)}; {_n(table)}."
    )
    return Figure(path, caption)


MIN_DAMPINGS = 2
"""Figs. 2, 3 and 9 draw a boundary over D: they need at least this many measured dampings."""


def skipped_reason(table: pd.DataFrame) -> str | None:
    """Why Figs. 2, 3 and 9 cannot be drawn honestly from ``table`` (None: they can).

    With fewer than `MIN_DAMPINGS` dampings on an axis there is no curve over D: Fig. 2's range
    of allowed D would be one point stretched into a band, Figs. 3 and 9 a frontier of one point.
    """
    few = {
        str(a): int(t["damping_ns_per_m"].nunique())
        for a, t in table.groupby("axis")
        if t["damping_ns_per_m"].nunique() < MIN_DAMPINGS
    }
    if not few:
        return None
    where = ", ".join(f"axis {a}: {n} damping" + ("" if n == 1 else "s") for a, n in few.items())
    return (
        f"Figs. 2, 3 and 9 not drawn: they show a boundary over the damping D and need at least "
        f"{MIN_DAMPINGS} dampings per axis ({where}); region.csv holds each measured bracket"
    )


def region_figures(table: pd.DataFrame, out: Path, ranges: pd.DataFrame | None = None) -> list[Figure]:
    """Figs. 2, 3 and 9 of a region table (and the D bisections, if any) into ``out``; none
    when `skipped_reason` says they cannot be drawn."""
    if skipped_reason(table) is not None:
        return []
    return [figure_2(table, out, ranges), figure_3(table, out), figure_9(table, out)]


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
