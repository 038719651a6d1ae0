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


def _tight_layout(fig) -> None:
    """fig.tight_layout(), applied once: it leaves a placeholder layout engine, for
    which savefig would draw the whole figure once more (without output) before
    drawing it for the file; without the engine it draws once, to the same pixels."""
    fig.tight_layout()
    fig.set_layout_engine(None)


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
    _tight_layout(fig)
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
    _tight_layout(fig)
    _save(fig, path)


def type2_figure(ev, path: Path) -> None:
    deep, high = analysis.stroke(ev)
    heights = np.linspace(deep, high, 6)[1:-1]
    ts = np.linspace(-1.2, 1.2, 241)
    PX, PY = np.meshgrid(ts, ts, indexing="ij")
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.9), sharey=True)
    for ax, zh in zip(axes, heights):
        x = np.stack([np.full_like(PX, zh), PX, PY], axis=-1).reshape(-1, 3)
        ok = analysis.reachable(ev, x)
        m = np.full(len(x), np.nan)
        m[ok] = analysis.type2_measure(ev, x[ok])
        m = m.reshape(PX.shape)
        cs = ax.pcolormesh(PX, PY, np.log10(np.maximum(m, 1e-6)), vmin=-6, vmax=-1, cmap="magma", shading="auto")
        ax.contour(PX, PY, np.nan_to_num(m, nan=1.0), levels=[1e-3], colors="cyan", linewidths=0.8)
        ax.set(xlabel="psi_x [rad]", title=f"O7z = {1e3 * zh:.0f} mm", aspect="equal")
    axes[0].set_ylabel("psi_y [rad]")
    fig.colorbar(cs, ax=axes, label="log10 normalised |det J_x| (white: unreachable)")
    fig.suptitle("Type-2 (forward-kinematic) singularity locus: det J_x = 0 (cyan: measure 1e-3)")
    _save(fig, path)


def write_all(model, out: Path, ev=None) -> None:
    """The four figures into ``out``; ``ev``: evaluators to share (made here if not given)."""
    out.mkdir(parents=True, exist_ok=True)
    ev = ev or analysis.evaluators(model)
    workspace_figure(ev, out / "workspace.png")
    type1_figure(ev, out / "type1_surface.png")
    type2_figure(ev, out / "type2_locus.png")
    mechanism_figure(model, out / "mechanism.png")


def figures(model, out: Path) -> dict:
    """The figures of merit (analysis.summary) and the four figures into ``out``,
    from one set of evaluators: the grids both need (the foot workspace, the
    stroke) are evaluated once. Returns the figures of merit (figures/summary.json)."""
    ev = analysis.evaluators(model)
    merit = analysis.summary(model, ev)
    write_all(model, Path(out), ev)
    return merit


def mechanism_figure(model, path: Path) -> None:
    """The leg at a slightly tilted pose, with the conventions' names."""
    from . import kinematics as kin
    g = model.geometry
    prm = g.params()
    x = np.array([0.5 * (-0.3995 - 0.098) * (g.l1 + g.l2) / 0.4, 0.15, -0.1])
    prog, out = model.programs["ik"]
    th_ph = kin.numeric(prog, out["theta"] + out["phi"])(prm, *[np.array([v]) for v in x])
    th, ph = np.array(th_ph[:3]).ravel(), np.array(th_ph[3:]).ravel()
    pprog, pout = model.programs["platform"]
    pose = np.array([float(np.asarray(v).ravel()[0]) for v in kin.numeric(pprog, pout["pose"])(prm, *[np.array([v])
                                                                                                       for v in x])])
    cx_, sx_, cy_, sy_, cz, sz = (np.cos(pose[3]), np.sin(pose[3]), np.cos(pose[4]), np.sin(pose[4]),
                                  np.cos(pose[5]), np.sin(pose[5]))
    R = (np.array([[1, 0, 0], [0, cx_, -sx_], [0, sx_, cx_]]) @ np.array([[cy_, 0, sy_], [0, 1, 0], [-sy_, 0, cy_]])
         @ np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]]))
    O7 = pose[:3]
    fig = plt.figure(figsize=(7, 7))
    ax = fig.add_subplot(projection="3d")
    t = np.linspace(0, 2 * np.pi, 100)
    ax.plot(g.b * np.cos(t), g.b * np.sin(t), 0 * t, "k--", linewidth=0.6)
    S = []
    for i, (al, be) in enumerate(zip(np.radians(g.limb_angles_deg), np.radians(g.platform_angles_deg))):
        e = np.array([np.cos(al), np.sin(al), 0.0])
        zh = np.array([0, 0, 1.0])
        O0 = g.b * e
        El = O0 + g.l1 * (np.cos(th[i]) * e - np.sin(th[i]) * zh)
        Si = El + g.l2 * (np.cos(ph[i]) * e - np.sin(ph[i]) * zh)
        S.append(Si)
        ax.plot(*np.array([O0, El]).T, color="tab:blue", linewidth=3)
        ax.plot(*np.array([El, Si]).T, color="tab:orange", linewidth=2)
        for pnt, lab in ((O0, f"O$_{{0{i + 1}}}$"), (El, f"O$_{{{i + 1}j}}$"), (Si, f"S$_{i + 1}$")):
            ax.scatter(*pnt, color="k", s=12)
            ax.text(*pnt, " " + lab, fontsize=9)
        ax.text(*(O0 + 0.04 * e), rf" $\alpha_{i + 1}$", fontsize=8, color="gray")
    S = np.array(S)
    ax.plot(*np.vstack([S, S[:1]]).T, color="tab:green", linewidth=2)
    F = O7 + R @ np.array([0, 0, -g.leg])
    ax.plot(*np.array([O7, F]).T, color="tab:red", linewidth=3)
    ax.scatter(*O7, color="k", s=14)
    ax.text(*O7, " O$_7$", fontsize=9)
    ax.scatter(*F, color="tab:red", s=80)
    ax.text(*F, "  F (foot)", fontsize=9)
    ax.quiver(0, 0, 0, 0, 0, 0.08, color="k", linewidth=1)
    ax.text(0, 0, 0.09, "z", fontsize=9)
    ax.quiver(0, 0, 0, 0.08, 0, 0, color="k", linewidth=1)
    ax.text(0.09, 0, 0, "x", fontsize=9)
    ax.set(xlabel="x [m]", ylabel="y [m]", zlabel="z [m]",
           title=f"3-RRS leg at x = (z {x[0]:.3f} m, psi_x {x[1]}, psi_y {x[2]} rad)\n"
                 "blue: lower links (theta), orange: upper links (phi), green: platform, red: leg and foot")
    ax.set_box_aspect((1, 1, 1.6))
    ax.view_init(elev=18, azim=-60)
    _save(fig, path)
