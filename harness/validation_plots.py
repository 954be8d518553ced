"""Figures of `gustrom validate`: FMU traces over the FOM's, and the error against the step size."""
from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

from .system import QUANTITIES, GustSystem

LABELS = {"theta_dot": "pitch rate θ̇ [rad/s]", "load_factor": "Δn_z [-]", "Fz": "ΔF_z [N]", "My": "ΔM_y [N m]",
          "phi_dot": "roll rate φ̇ [rad/s]", "psi_dot": "yaw rate ψ̇ [rad/s]", "Fy": "ΔF_y [N]",
          "Mx": "ΔM_x [N m]", "Mz": "ΔM_z [N m]"}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_cases(gs: GustSystem, runs: Mapping[str, Mapping], report_dir: Path) -> list[Path]:
    """``fmu_<case>.png``: split and coupled FMU traces over the FOM reference, one panel per quantity."""
    plt = _pyplot()
    report_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for case in gs.cases:
        ref = case.reference_trace()
        quantities = QUANTITIES[case.direction]
        fig, axes = plt.subplots(len(quantities), 1, figsize=(8, 2.2 * len(quantities)), sharex=True)
        for ax, q in zip(axes, quantities):
            ax.plot(ref.time, ref.columns[q], "k-", lw=1.6, label="FOM reference")
            for system, style in (("split", "r--"), ("coupled", "b:")):
                tr = runs[case.name][system].trace
                ax.plot(tr.time, tr.columns[q], style, lw=1.2, label=f"{system} FMUs (fmpy)")
            if case.t_from > 0:
                ax.axvspan(0.0, case.t_from, color="0.9", zorder=0)
            ax.set_ylabel(LABELS.get(q, q))
            ax.grid(alpha=0.3)
        axes[0].legend(loc="best", fontsize=8)
        axes[0].set_title(case.title + (f" (compared from t = {case.t_from:g} s)" if case.t_from > 0 else ""))
        axes[-1].set_xlabel("time [s]")
        fig.tight_layout()
        path = report_dir / f"fmu_{case.name}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def plot_convergence(conv: list[dict], report_dir: Path, scheme: str = "Jacobi") -> Path:
    """``fmu_convergence.png``: error against the communication step (log-log) with a first-order slope."""
    plt = _pyplot()
    h = np.array([c["step_s"] for c in conv])
    e = np.array([c["error"] for c in conv])
    fig, ax = plt.subplots(figsize=(5.5, 4))
    ax.loglog(1000 * h, e, "o-", label=f"split FMUs ({scheme})")
    ax.loglog(1000 * h, e[-1] * h / h[-1], "k--", lw=0.8, label="first order")
    from matplotlib.ticker import NullLocator

    ax.xaxis.set_minor_locator(NullLocator())
    ax.set_xticks(1000 * h, [f"{1000 * x:g}" for x in h])
    ax.set_xlabel("communication step h [ms]")
    ax.set_ylabel("max NRMSE against the finest run")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = report_dir / "fmu_convergence.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
