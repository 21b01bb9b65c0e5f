"""Where a trained genie-DRL loses against greedy-genie on `paper`: deliveries, idle UAVs, distances.

    python benchmarks/diagnose_schedule.py greedy RUN_DIR [RUN_DIR ...] [--seeds 100,101,102] [--slots 4000]

Simulates each policy with the genie predictor and prints, per slot: deliveries, scheduled and
active devices, the share of UAV-slots away (flying home or charging), UAVs in service that serve
nobody, services by a UAV in service and the mean Manhattan distance (cells) from that UAV's
post-move cell to the device it serves, services while away (straight to the BS), and the summed
transmit power in units of P_ref / D (P_ref: a device right below its UAV), which is the power
term of r(t) divided by zeta1, and the age left on the table: per slot, the summed ages of the U
oldest active devices minus those of the active devices served, which is 0 for a schedule that always
serves the U oldest active devices (the best one-slot AoI schedule when power and regret do not count).
"""

from __future__ import annotations

import argparse

import numpy as np

from analysis import simulate
from desim_uav.scenario import load_scenario
from desim_uav.world import build_world
from policies.base import Policy
from policies.registry import make_policy


class _Recording(Policy):
    """``inner``, plus what it saw (ages, genie activity) and chose, slot by slot."""

    def __init__(self, inner: Policy):
        super().__init__()
        self.inner, self.name, self.predictor, self.privileged = inner, inner.name, inner.predictor, inner.privileged
        self.seen: list[tuple[list, list, list]] = []

    def reset(self, seed=None, context=None) -> None:
        self.inner.reset(seed, context)

    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        action, state = self.inner.predict(observation, state, episode_start, deterministic)
        self.seen.append((observation.tolist("aoi"), observation.tolist("prob"), [int(d) for d in action[:, 0]]))
        return action, state


def age_left(seen, n_uavs: int) -> float:
    """Mean over slots of (ages of the U oldest active devices) - (ages of the active devices served)."""
    total = 0.0
    for aoi, prob, served in seen:
        active = [a for a, p in zip(aoi, prob, strict=True) if p > 0.5]
        best = sum(sorted(active, reverse=True)[:n_uavs])
        total += best - sum(aoi[d] for d in set(served) if d >= 0 and prob[d] > 0.5)
    return total / max(len(seen), 1)


def diagnose(policy_name: str, seeds: list[int], slots: int, scenario: str = "paper") -> dict[str, float]:
    world = build_world(load_scenario(scenario))
    dev_cell = np.asarray(world.device_cell)
    policy = _Recording(make_policy(policy_name))
    tot = dict(slots=0, deliveries=0, scheduled=0, active=0, away=0, idle=0, by_uav=0, dist=0, direct=0, power=0.0)
    for seed in seeds:
        a = simulate(scenario, policy, slots, seed=seed, predictor="genie").arrays
        tot["slots"] += len(a["deliveries"])
        tot["deliveries"] += int(a["deliveries"].sum())
        tot["scheduled"] += int(a["scheduled"].sum())
        tot["active"] += int(a["active_count"].sum())
        tot["power"] += float(a["power_sum_w"].sum())
        in_service = a["mode"] == 0
        tot["away"] += int((~in_service).sum())
        served = a["served"]
        tot["idle"] += int(((served < 0) & in_service).sum())
        tot["direct"] += int(((served >= 0) & ~in_service).sum())
        for u in range(served.shape[1]):
            ok = (served[:, u] >= 0) & in_service[:, u]
            tot["by_uav"] += int(ok.sum())
            tot["dist"] += int(np.abs(dev_cell[served[ok, u]] - a["uav_cell"][ok, u]).sum())
    s, n_uavs = tot["slots"], world.n_uavs
    return {
        "deliveries/slot": tot["deliveries"] / s,
        "scheduled/slot": tot["scheduled"] / s,
        "active/slot": tot["active"] / s,
        "away share": tot["away"] / (n_uavs * s),
        "idle in service/slot": tot["idle"] / s,
        "served by a UAV/slot": tot["by_uav"] / s,
        "L1 to served (cells)": tot["dist"] / max(tot["by_uav"], 1),
        "served while away/slot": tot["direct"] / s,
        "power/slot (P_ref/D)": tot["power"] / s / world.power_ref_w / world.n_devices,
        "age left/slot": age_left(policy.seen, n_uavs),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("policies", nargs="+", help="policy names or trained run folders (genie predictor)")
    ap.add_argument("--seeds", default="100,101,102")
    ap.add_argument("--slots", type=int, default=4000)
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    rows = {p: diagnose(p, seeds, args.slots) for p in args.policies}
    keys = list(next(iter(rows.values())))
    print("| policy | " + " | ".join(keys) + " |")
    print("| --- |" + " ---: |" * len(keys))
    for p, r in rows.items():
        print(f"| {p} | " + " | ".join(f"{r[k]:.3f}" for k in keys) + " |")


if __name__ == "__main__":
    main()
