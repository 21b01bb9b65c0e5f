"""What a decentralised learner costs against the central one: training speed per UAV decision, acting per slot.

    python benchmarks/team_cost.py [--uavs 2,4] [--steps 6000] [--repeats 2]

For each UAV count, `paper` with that many UAVs and the FA, every learner of ``DqnConfig.learner``
(central, independent, vdn) trains ``--steps`` UAV decisions with the default recipe as `desim-uav train`
runs it (its held-out evaluations included, one torch thread), then its trained policy simulates 2 000
slots (best of 3; greedy@fa beside them). The learners alternate within a repeat, so each ratio against
the central learner is taken from the same minutes of this noisy machine. Prints one markdown table.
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


def slot_cost(sc, policy, slots: int = 2000) -> float:
    """Seconds per slot of one simulation with the FA, best of 3."""
    from analysis import simulate

    best = float("inf")
    for _ in range(3):
        t = time.perf_counter()
        simulate(sc, policy, slots=slots, seed=1000, predictor="fa")
        best = min(best, (time.perf_counter() - t) / slots)
    return best


def main() -> None:
    from desim_uav.scenario import load_scenario
    from policies import make_policy

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--uavs", default="2,4", help="UAV counts, comma-separated")
    ap.add_argument("--steps", type=int, default=6000, help="UAV decisions per training")
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(1)
    learners = ("central", "independent", "vdn")
    print("| U | learner | decisions/s in training | / central | ms per slot, acting | / central | greedy@fa ms/slot |")
    print("| ---: | --- | --- | --- | --- | --- | ---: |")
    for u in (int(x) for x in args.uavs.split(",")):
        sc = load_scenario("paper").override({"uav.count": u})
        rates: dict[str, list[float]] = {k: [] for k in learners}
        costs: dict[str, list[float]] = {k: [] for k in learners}
        greedy = []
        for _ in range(args.repeats):
            for learner in learners:
                rate, folder = train_rate(sc, learner, args.steps)
                try:
                    rates[learner].append(rate)
                    costs[learner].append(slot_cost(sc, make_policy(folder)))
                finally:
                    shutil.rmtree(folder)
            greedy.append(slot_cost(sc, make_policy("greedy")))
        for learner in learners:
            r = [a / b for a, b in zip(rates[learner], rates["central"], strict=True)]
            c = [a / b for a, b in zip(costs[learner], costs["central"], strict=True)]
            print(f"| {u} | {learner} | {' / '.join(f'{x:,.0f}' for x in rates[learner])} | "
                  f"{' / '.join(f'{x:.2f}x' for x in r)} | {' / '.join(f'{x * 1e3:.3f}' for x in costs[learner])} | "
                  f"{' / '.join(f'{x:.2f}x' for x in c)} | {min(greedy) * 1e3:.3f} |")


if __name__ == "__main__":
    main()
