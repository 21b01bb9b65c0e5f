"""Where a team's UAV-slots go: delivered, or wasted and why (docs/REPRODUCTION.md, "Central against decentralised learners").

    python benchmarks/team_waste.py out/sweep-team [--uavs 2,4] [--families drl-vdn@fa,drl-ind@fa] [--train-seed 0]

For each (UAV count, family) of a sweep of ``scenarios/sweep_team.toml``, the agent of ``--train-seed``
simulates ``--slots`` slots of `paper` on evaluation seed ``--seed``. Every UAV-slot is counted once:

* delivered: the UAV's device was active;
* wasted, nothing active left: every active device was served by another UAV;
* wasted, the unserved active devices are another UAV's: some active device went unserved, but each belongs to
  another UAV (:func:`desim_uav.envs.features.nearest_uav` at the slot's start, docs/MODEL.md#claims), so this
  agent could not take it;
* wasted, an own active device unserved: one of its own devices was active and left.

Prints one markdown table of per-slot means. Slot 0 is left out: the record keeps each slot's end cells, so a slot's
start is the previous slot's end.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

COLUMNS = ("delivered", "wasted, nothing active left", "wasted, the unserved active devices are another UAV's",
           "wasted, an own active device unserved")


def breakdown(W: np.ndarray, served: np.ndarray, start_cells: np.ndarray, device_cells: np.ndarray) -> np.ndarray:
    """Per-slot means of the four counts of the module docstring, from activity W (T, D), the served devices
    (T, U, -1 for none) and the UAVs' cells at each slot's start (T, U, 2)."""
    from desim_uav.envs.features import nearest_uav

    counts = np.zeros(4)
    for t in range(len(W)):
        active = set(np.flatnonzero(W[t]).tolist())
        unserved = active - set(served[t].tolist())
        owner = nearest_uav(start_cells[t], device_cells)
        for u, d in enumerate(served[t].tolist()):
            if d in active:
                counts[0] += 1
            elif not unserved:
                counts[1] += 1
            elif all(owner[x] != u for x in unserved):
                counts[2] += 1
            else:
                counts[3] += 1
    return counts / len(W)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep", type=Path, help="a sweep folder of scenarios/sweep_team.toml")
    ap.add_argument("--uavs", default="2,4")
    ap.add_argument("--families", default="drl-vdn@fa,drl-ind@fa")
    ap.add_argument("--train-seed", type=int, default=0)
    ap.add_argument("--seed", type=int, default=1000)
    ap.add_argument("--slots", type=int, default=4000)
    args = ap.parse_args()

    from analysis import simulate
    from desim_uav.scenario import load_scenario
    from desim_uav.world import build_world
    from policies import make_policy

    agents = json.loads((args.sweep / "manifest.json").read_text())["agents"]
    print("| U | family | " + " | ".join(COLUMNS) + " |")
    print("| ---: | --- |" + " ---: |" * len(COLUMNS))
    for u in (int(x) for x in args.uavs.split(",")):
        for family in args.families.split(","):
            agent = next(a["agent_id"] for a in agents if a["policy"] == family and a["train_seed"] == args.train_seed
                         and a["vary"].get("uav.count") == u)
            sc = load_scenario("paper").override({"uav.count": u})
            policy = make_policy(str(args.sweep / "agents" / agent))
            rec = simulate(sc, policy, slots=args.slots, seed=args.seed, predictor="fa", full=True)
            a = rec.arrays
            row = breakdown(a["W"][1:], a["served"][1:], a["uav_cell"][:-1], build_world(sc, args.seed).device_cell)
            print(f"| {u} | {family.split('@')[0]} | " + " | ".join(f"{v:.2f}" for v in row) + " |")


if __name__ == "__main__":
    main()
