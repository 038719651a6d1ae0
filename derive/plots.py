"""Figures of the workspace and the singularity loci (PNG, deterministic).

Emission side: turns the arrays of derive.analysis into files. Fixed grids,
fixed sizes, the Agg backend and no metadata, so the same versions give the
same bytes.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import analysis  # noqa: E402

plt.rcParams.update({"figure.dpi": 100, "savefig.dpi": 100, "font.size": 9, "axes.grid": True,
                     "grid.alpha": 0.3, "svg.hashsalt": "pmleg", "path.simplify": False})


def _save(fig, path: Path) -> None:
    fig.savefig(path, format="png", metadata={"Software": None})
    plt.close(fig)


def workspace_figure(ev, path: Path) -> None:
    x, F, volume = analysis.foot_workspace(ev)
    mm = 1e3 * F
    fig = plt.figure(figsize=(10, 8))
    ax = fig.add_subplot(2, 2, 1)
    sel = np.abs(F[:, 1]) < 2.5e-3
    ax.scatter(mm[sel, 0], mm[sel, 2], s=1, c="tab:blue")
    ax.set(xlabel="foot x [mm]", ylabel="foot z [mm]", title="vertical section |y| < 2.5 mm", aspect="equal")
    ax = fig.add_subplot(2, 2, 2)
    sel = np.abs(F[:, 0]) < 2.5e-3
    ax.scatter(mm[sel, 1], mm[sel, 2], s=1, c="tab:orange")
    ax.set(xlabel="foot y [mm]", ylabel="foot z [mm]", title="vertical section |x| < 2.5 mm", aspect="equal")
    ax = fig.add_subplot(2, 2, 3)
    levels = np.quantile(F[:, 2], [0.2, 0.5, 0.8])
    for level, colour in zip(levels, ("tab:green", "tab:purple", "tab:red")):
        sel = np.abs(F[:, 2] - level) < 2.5e-3
        ax.scatter(mm[sel, 0], mm[sel, 1], s=1, c=colour, label=f"z = {1e3 * level:.0f} mm")
    ax.set(xlabel="foot x [mm]", ylabel="foot y [mm]", title="horizontal slices (+-2.5 mm)", aspect="equal")
    ax.legend(loc="upper right", markerscale=8)
    ax = fig.add_subplot(2, 2, 4, projection="3d")
    sub = slice(None, None, max(1, len(F) // 6000))
    ax.scatter(mm[sub, 0], mm[sub, 1], mm[sub, 2], s=1, c=mm[sub, 2], cmap="viridis")
    ax.set(xlabel="x [mm]", ylabel="y [mm]", zlabel="z [mm]", title=f"|psi| <= 1 rad: {1e3 * volume:.1f} litres")
    fig.suptitle("Reachable foot workspace (foot centre, base frame)")
    fig.tight_layout()
    _save(fig, path)


def type1_figure(ev, path: Path) -> None:
    ts, deep, high = analysis.boundary_surface(ev)
    PX, PY = np.meshgrid(ts, ts, indexing="ij")
    fig = plt.figure(figsize=(11, 4.6))
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    for Z, colour in ((deep, "tab:blue"), (high, "tab:red")):
        r = np.abs(Z)              # radius |O7z|, azimuth psi_x, polar angle psi_y (the report's Figure 3.5)
        X, Y, W = r * np.sin(PY) * np.cos(PX), r * np.sin(PY) * np.sin(PX), r * np.cos(PY)
        ax.plot_wireframe(1e3 * X, 1e3 * Y, 1e3 * W, rstride=4, cstride=4, color=colour, linewidth=0.5)
    ax.set(xlabel="x [mm]", ylabel="y [mm]", zlabel="[mm]",
           title="type-1 surface, spherical coordinates\nradius |O7z|, azimuth psi_x, polar psi_y")
    for k, (Z, name) in enumerate(((deep, "deep end (limb stretched)"), (high, "high end (limb folded)"))):
        ax = fig.add_subplot(1, 3, 2 + k)
        cs = ax.contourf(PX, PY, 1e3 * Z, levels=20, cmap="viridis")
        fig.colorbar(cs, ax=ax, label="O7z on the type-1 surface [mm]")
        ax.set(xlabel="psi_x [rad]", ylabel="psi_y [rad]", title=name, aspect="equal")
    fig.suptitle("Type-1 (inverse-kinematic) singularity surface: boundary of the reachable workspace")
    fig.tight_layout()
    _save(fig, path)


def type2_figure(ev, path: Path) -> None:
    deep, high = analysis.stroke(ev)
    heights = np.linspace(deep, high, 6)[1:-1]
    ts = np.linspace(-1.2, 1.2, 241)
    PX, PY = np.meshgrid(ts, ts, indexing="ij")
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.9), sharey=True)
    for ax, zh in zip(axes, heights):
        x = np.stack([np.full_like(PX, zh), PX, PY], axis=-1).reshape(-1, 3)
        with np.errstate(invalid="ignore", divide="ignore"):
            m = analysis.type2_measure(ev, x).reshape(PX.shape)
        m = np.where(analysis.reachable(ev, x).reshape(PX.shape), m, np.nan)
        cs = ax.pcolormesh(PX, PY, np.log10(np.maximum(m, 1e-6)), vmin=-6, vmax=-1, cmap="magma", shading="auto")
        ax.contour(PX, PY, np.nan_to_num(m, nan=1.0), levels=[1e-3], colors="cyan", linewidths=0.8)
        ax.set(xlabel="psi_x [rad]", title=f"O7z = {1e3 * zh:.0f} mm", aspect="equal")
    axes[0].set_ylabel("psi_y [rad]")
    fig.colorbar(cs, ax=axes, label="log10 normalised |det J_x| (white: unreachable)")
    fig.suptitle("Type-2 (forward-kinematic) singularity locus: det J_x = 0 (cyan: measure 1e-3)")
    _save(fig, path)


def write_all(model, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    ev = analysis.evaluators(model)
    workspace_figure(ev, out / "workspace.png")
    type1_figure(ev, out / "type1_surface.png")
    type2_figure(ev, out / "type2_locus.png")
