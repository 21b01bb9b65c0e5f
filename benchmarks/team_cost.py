"""What a decentralised learner costs against the central one: training speed per UAV decision, acting per slot.

    python benchmarks/team_cost.py [--uavs 2,4] [--steps 6000] [--repeats 3]

For each UAV count, `paper` with that many UAVs and the FA, every learner of ``DqnConfig.learner``
(central, independent, vdn) trains ``--steps`` UAV decisions with the default recipe as `desim-uav train`
runs it (its held-out evaluations included, one torch thread), ``--repeats`` times, the learners taking
turns within a repeat; the training ratio is the best rate against the central learner's best. Then the
first repeat's policies (and greedy@fa) simulate 2 000 slots each, taking turns for 5 rounds, and each
keeps its best round. Taking turns and keeping the best is what holds the ratios still on this noisy
machine, where one run of the same command drifts by up to 2x. Prints one markdown table.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time

import torch


def train_rate(sc, learner: str, steps: int) -> tuple[float, str]:
    """(UAV decisions per second of a training run, its folder; the caller removes it)."""
    from policies.dqn.config import DqnConfig
    from policies.dqn.train import train

    d = tempfile.mkdtemp(prefix=f"team-cost-{learner}-")
    cfg = DqnConfig.from_recipe("tuned", total_timesteps=steps, learner=learner, eval={"every": steps // 2})
    t = time.perf_counter()
    train(sc, "fa", cfg, d)
    return steps / (time.perf_counter() - t), d


def slot_costs(sc, policies: dict, rounds: int = 5, slots: int = 2000) -> dict[str, float]:
    """Seconds per slot of one simulation with the FA for each policy, the best of ``rounds`` rounds in which the
    policies take turns (so a slow minute of the machine falls on all of them, and the best run escapes it)."""
    from analysis import simulate

    best = dict.fromkeys(policies, float("inf"))
    for _ in range(rounds):
        for name, policy in policies.items():
            t = time.perf_counter()
            simulate(sc, policy, slots=slots, seed=1000, predictor="fa")
            best[name] = min(best[name], (time.perf_counter() - t) / slots)
    return best


def main() -> None:
    from desim_uav.scenario import load_scenario
    from policies import make_policy

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--uavs", default="2,4", help="UAV counts, comma-separated")
    ap.add_argument("--steps", type=int, default=6000, help="UAV decisions per training")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    torch.set_num_threads(1)
    learners = ("central", "independent", "vdn")
    print("| U | learner | decisions/s in training, each repeat | best / central's best | ms per slot, acting (best) "
          "| / central | greedy@fa ms/slot |")
    print("| ---: | --- | --- | ---: | ---: | ---: | ---: |")
    for u in (int(x) for x in args.uavs.split(",")):
        sc = load_scenario("paper").override({"uav.count": u})
        rates: dict[str, list[float]] = {k: [] for k in learners}
        folders: dict[str, str] = {}
        try:
            for _ in range(args.repeats):
                for learner in learners:
                    rate, folder = train_rate(sc, learner, args.steps)
                    rates[learner].append(rate)
                    if learner in folders:
                        shutil.rmtree(folder)
                    else:
                        folders[learner] = folder
            cost = slot_costs(sc, {**{k: make_policy(f) for k, f in folders.items()}, "greedy": make_policy("greedy")})
        finally:
            for folder in folders.values():
                shutil.rmtree(folder)
        for learner in learners:
            print(f"| {u} | {learner} | {' / '.join(f'{x:,.0f}' for x in rates[learner])} | "
                  f"{max(rates[learner]) / max(rates['central']):.2f}x | {cost[learner] * 1e3:.3f} | "
                  f"{cost[learner] / cost['central']:.2f}x | {cost['greedy'] * 1e3:.3f} |")


if __name__ == "__main__":
    main()
