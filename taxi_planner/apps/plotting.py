"""Figures in the style of the paper's Figs. 3-5, against s."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..plan import Plan  # noqa: E402
from ..route.geometry import Grid  # noqa: E402


def plot_plan(plan: Plan, path: str) -> None:
    """Speed and limit, T_avg / T_diff, F_yf, steering angle and rate; saved as PNG. The
    efforts and the steering angle are drawn as held over their intervals (steps)."""
    s = plan.grid.s
    fig, axes = plt.subplots(5, 1, figsize=(10, 12), sharex=True)
    axes[0].plot(s, plan.v, label="v")
    axes[0].plot(s, plan.grid.speed_limit, "--", label="limit")
    axes[0].set_ylabel("speed [m/s]")
    held = dict(drawstyle="steps-post")
    axes[1].plot(s, 0.5 * (plan.torque_left + plan.torque_right) / 1e3, label="T_avg", **held)
    axes[1].plot(s, (plan.torque_right - plan.torque_left) / 1e3, label="T_diff", **held)
    axes[1].set_ylabel("torque [kN m]")
    axes[2].plot(s, plan.nose_gear_force / 1e3, **held)
    axes[2].axhline(plan.params.aircraft.nose_force_max / 1e3, ls="--", c="k", lw=0.8)
    axes[2].axhline(-plan.params.aircraft.nose_force_max / 1e3, ls="--", c="k", lw=0.8)
    axes[2].set_ylabel("F_yf [kN]")
    axes[3].plot(s, np.rad2deg(plan.steering_angle), **held)
    axes[3].set_ylabel("delta [deg]")
    axes[4].plot(s, np.rad2deg(plan.steering_rate))
    axes[4].set_ylabel("d delta/dt [deg/s]")
    axes[4].set_xlabel("s [m]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper right")
    summ = plan.summary
    fig.suptitle(f"{plan.cornering_model} model, eps = {plan.epsilon:g}: "
                 f"{summ['travel_time_s']:.1f} s, {summ['fuel_kg']:.2f} kg")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_comparison(grid: Grid, s_rec: np.ndarray, v_rec: np.ndarray, plans: dict[str, Plan],
                    path: str) -> None:
    """Recorded speed v_rec (m/s) against s_rec (m) and the plans' speeds on the grid, and
    the path's curvature; saved as PNG."""
    fig, (ax, kx) = plt.subplots(2, 1, figsize=(10, 7), sharex=True,
                                 gridspec_kw={"height_ratios": [2, 1]})
    ax.plot(s_rec, v_rec, label="recorded (ADS-B, smoothed)", lw=1.2)
    for name, plan in plans.items():
        ax.plot(grid.s, plan.v, label=f"{name.replace('_', '-')}: "
                f"{plan.summary['travel_time_s']:.0f} s, {plan.summary['fuel_kg']:.2f} kg")
    ax.plot(grid.s, grid.speed_limit, "--", c="gray", lw=0.8, label="limit")
    ax.set_ylabel("speed [m/s]")
    ax.legend(loc="upper right")
    kx.plot(grid.s, grid.curvature * 1e3)
    kx.set_ylabel("curvature [1/km]")
    kx.set_xlabel("s [m]")
    for a in (ax, kx):
        a.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
