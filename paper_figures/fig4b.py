"""Fig. 4b: the trajectories of 2 UAVs over 10 devices, the lower devices more active (zeta = (25, 500)).

The scenario is the profile's with ten devices at fixed grid points, five in
the lower half of the grid and five in the upper half, and explicit traffic
as the paper describes it: the event that drives the lower devices has a large
eps^1 and a small eps^0 (on 5/6 of the time), and their p_dk are higher. A
DRL agent (``fig4b_predictor``, FA by default; the paper draws LSTM-DRL) is
trained on this scenario and cached like every agent; greedy-AoI fed by the FA
is drawn beside it for comparison. Both fly one ``fig4b_slots``-slot episode
(seed eval_seed) from the depots.

The paper's claim, "both UAVs tend to spend more time navigating near the
bottom of the map", is measured as the share of slots each UAV spends in the
lower half (y < 0) against the lower half's share of the grid (5/11; the
middle row y = 0 counts as neither).

Writes fig4b.{png,pdf}, fig4b.npz (positions over time, device positions and
activity, served devices) and fig4b_summary.json.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from analysis import resolve
from analysis.plots import save_figure
from desim_uav.recorder import atomic_savez
from desim_uav.scenario import load_scenario
from desim_uav.simulation import simulate
from desim_uav.world import build_world
from paper_figures import agent_cache, runner, style, writers
from paper_figures.plotting import FORMATS, figure
from paper_figures.profiles import Profile
from paper_figures.runner import Progress

LOWER = [[-400.0, -400.0], [-200.0, -300.0], [0.0, -400.0], [200.0, -200.0], [400.0, -300.0]]
UPPER = [[-400.0, 300.0], [-200.0, 400.0], [0.0, 200.0], [200.0, 400.0], [400.0, 200.0]]
#: event 0 drives the lower devices: P(on) = 0.02 / (0.02 + 0.004) = 5/6; events 1, 2 are on 1/3 of the time
EPS_ON = [0.02, 0.004, 0.004]
EPS_OFF = [0.004, 0.008, 0.008]
ACTIVATION = [[0.9, 0.2, 0.0]] * 5 + [[0.0, 0.4, 0.3]] * 5


def scenario(profile: Profile):
    """The Fig. 4b scenario: the profile's, with the devices and traffic above and the profile's zeta."""
    base = agent_cache.scenario_for(profile)
    return load_scenario(base).override({
        "name": f"{base.name}-fig4b", "devices.count": 10, "devices.positions": LOWER + UPPER,
        "events.count": 3, "events.eps_on": EPS_ON, "events.eps_off": EPS_OFF, "events.activation": ACTIVATION,
    })


def lower_share(xy: np.ndarray) -> list[float]:
    """Per UAV, the share of slots with y < 0 (``xy`` (T, U, 2) in metres, BS at the origin)."""
    return [float(np.mean(xy[:, u, 1] < 0)) for u in range(xy.shape[1])]


def _draw(ax, world, tr, title: str) -> None:
    cells = world.cells
    half = (cells - 1) / 2 * world.scenario.grid.spacing_m
    g = np.linspace(-half, half, cells)
    gx, gy = np.meshgrid(g, g)
    ax.scatter(gx, gy, s=3, color="0.8", zorder=1)
    depots = (world.depots.astype(float) - (cells - 1) / 2) * world.scenario.grid.spacing_m
    ax.scatter(depots[:, 0], depots[:, 1], marker="s", s=70, color="k", zorder=2, label="depot")
    ax.scatter([0], [0], marker="^", s=110, color="tab:red", zorder=2, label="BS")
    sc = ax.scatter(world.device_xy[:, 0], world.device_xy[:, 1], c=world.stationary_activity, cmap="viridis",
                    vmin=0, vmax=1, s=90, marker="o", edgecolors="k", zorder=3, label="device")
    for u in range(tr["uav_xy"].shape[1]):
        xy = tr["uav_xy"][:, u]
        jitter = (u - 0.5) * 12.0  # two UAVs on one edge stay visible
        color = ("tab:blue", "tab:orange")[u % 2]
        ax.plot(xy[:, 0] + jitter, xy[:, 1] + jitter, lw=1.2, alpha=0.8, color=color, label=f"UAV {u + 1}", zorder=4)
        ax.plot(xy[0, 0] + jitter, xy[0, 1] + jitter, "o", mfc="white", mec=color, mew=2, ms=7, zorder=5)
    ax.set_aspect("equal")
    ax.set_xlim(-half - 60, half + 60)
    ax.set_ylim(-half - 60, half + 60)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=10)
    return sc


def run(profile: Profile, out_dir: Path, progress: Progress | None = None) -> list[Path]:
    """Fig. 4b: trajectories of 2 UAVs, lower devices more active."""
    out_dir = Path(out_dir)
    sc = scenario(profile)
    (drl,) = agent_cache.agents(profile, sc, profile.fig4b_predictor, out_dir, progress, seeds=profile.train_seeds[:1])
    world = build_world(sc, profile.eval_seed)
    name = {"fa": "FA-DRL", "lstm": "LSTM-DRL", "bayes": "Bayes-DRL", "genie": "genie-DRL"}[profile.fig4b_predictor]
    fig, axes = figure(11.5, 5.4, ncols=2)
    summary: dict = {"profile": profile.name, "learner": profile.learner, "slots": profile.fig4b_slots, "seed": profile.eval_seed,
                     "device_activity": world.stationary_activity, "lower_half_grid_share": 5 / 11, "policies": {}}
    arrays: dict[str, np.ndarray] = {"device_xy": world.device_xy, "activity": world.stationary_activity}
    for ax, (label, spec, key) in zip(axes, ((name, str(drl), "drl"), ("greedy-AoI (FA)", "greedy@fa", "greedy")), strict=True):
        pol, pred = resolve.policy(spec)
        rec = simulate(world, pol, profile.fig4b_slots, predictor=pred, full=True)
        tr = rec.trace_arrays()
        share = lower_share(tr["uav_xy"])
        sc_map = _draw(ax, world, tr, f"{label}: share of slots in the lower half "
                       + ", ".join(f"{s:.2f}" for s in share))
        served = tr["served"]
        lower_dev = world.device_xy[:, 1] < 0
        hits = served[served >= 0]
        summary["policies"][label] = {
            "lower_half_share_per_uav": share,
            "share_of_services_to_lower_devices": float(np.mean(lower_dev[hits])) if hits.size else None,
            "mean_aoi": float(tr["A"].mean()),
        }
        arrays[f"{key}_uav_xy"] = tr["uav_xy"]
        arrays[f"{key}_served"] = served
    fig.colorbar(sc_map, ax=axes, shrink=0.8, label="device activity P(w_d = 1)")
    handles, labels = axes[1].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=5, fontsize=8, bbox_to_anchor=(0.45, 0.03))
    cap = style.caption(profile, extra=f"one {profile.fig4b_slots}-slot episode, seed {profile.eval_seed}; "
                         f"zeta = ({profile.zeta[0]:g}, {profile.zeta[1]:g}); open circles: positions after the first slot")
    for ax in axes:
        ax.grid(alpha=0.2)
    fig.suptitle("Fig. 4b: trajectories of 2 UAVs, lower devices more active", fontsize=11)
    fig.text(0.45, 0.0, cap, ha="center", va="top", fontsize=7, wrap=True)
    written = save_figure(fig, out_dir / "fig4b", FORMATS)
    written.append(atomic_savez(out_dir / "fig4b.npz", arrays))
    written.append(writers.write_json(out_dir / "fig4b_summary.json", summary))
    return written


if __name__ == "__main__":
    raise SystemExit(runner.script_main("fig4b", run))
