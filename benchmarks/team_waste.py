"""Where a team's UAV-slots go: delivered, or wasted and why (docs/REPRODUCTION.md, "Central against decentralised learners").

    python benchmarks/team_waste.py out/sweep-team [--uavs 2,4] [--families drl-vdn@fa,drl-ind@fa] [--train-seed 0]

For each (UAV count, family) of a sweep of ``scenarios/sweep_team.toml``, the agent of ``--train-seed``
simulates ``--slots`` slots of `paper` on evaluation seed ``--seed``. Every UAV-slot is counted once:

* delivered: the UAV's device was active;
* wasted, nothing active left: every active device was served by another UAV;
* wasted, the unserved active devices are another UAV's: some active device went unserved, but each belonged to
  another UAV that slot (:class:`desim_uav.envs.features.Claims`, docs/MODEL.md#claims), so this agent could not
  take it;
* wasted, an own active device unserved: one of its own devices was active and left.

Prints one markdown table of per-slot means.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

COLUMNS = ("delivered", "wasted, nothing active left", "wasted, the unserved active devices are another UAV's",
           "wasted, an own active device unserved")


def breakdown(W: np.ndarray, served: np.ndarray, owners: np.ndarray) -> np.ndarray:
    """Per-slot means of the four counts of the module docstring, from activity W (T, D), the served devices
    (T, U, -1 for none) and each slot's owner of every device (T, D)."""
    counts = np.zeros(4)
    for t in range(len(W)):
        active = set(np.flatnonzero(W[t]).tolist())
        unserved = active - set(served[t].tolist())
        for u, d in enumerate(served[t].tolist()):
            if d in active:
                counts[0] += 1
            elif not unserved:
                counts[1] += 1
            elif all(owners[t][x] != u for x in unserved):
                counts[2] += 1
            else:
                counts[3] += 1
    return counts / len(W)


def owners_of(sc, policy, slots: int, seed: int):
    """The record of ``policy`` on ``sc`` and the owners its claims gave every slot: each slot's
    :meth:`Claims.leave`, its owners worked out afresh from the same cells and predicted activity (``leave``
    keeps them per case, so it does not call :meth:`Claims.owners` every slot)."""
    from analysis import simulate
    from desim_uav.envs.features import Claims

    kept, leave = [], Claims.leave

    def spy(self, states, masks, layout, uav_cells):
        kept.append(self.owners(uav_cells, states[0, layout.prob]))
        return leave(self, states, masks, layout, uav_cells)

    Claims.leave = spy
    try:
        rec = simulate(sc, policy, slots=slots, seed=seed, predictor="fa", full=True)
    finally:
        Claims.leave = leave
    if len(kept) != slots:
        raise RuntimeError(f"{policy.name}: {len(kept)} claims for {slots} slots; is it a team policy?")
    return rec, np.array(kept)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep", type=Path, help="a sweep folder of scenarios/sweep_team.toml")
    ap.add_argument("--uavs", default="2,4")
    ap.add_argument("--families", default="drl-vdn@fa,drl-ind@fa")
    ap.add_argument("--train-seed", type=int, default=0)
    ap.add_argument("--seed", type=int, default=1000)
    ap.add_argument("--slots", type=int, default=4000)
    args = ap.parse_args()

    from desim_uav.scenario import load_scenario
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
            rec, owners = owners_of(sc, policy, args.slots, args.seed)
            row = breakdown(rec.arrays["W"], rec.arrays["served"], owners)
            print(f"| {u} | {family.split('@')[0]} | " + " | ".join(f"{v:.2f}" for v in row) + " |")


if __name__ == "__main__":
    main()
