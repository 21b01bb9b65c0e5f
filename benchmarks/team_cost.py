"""What a decentralised learner costs against the central one: training speed per UAV decision, acting per slot.

    python benchmarks/team_cost.py [--uavs 2,4] [--steps 6000] [--repeats 3]
    python benchmarks/team_cost.py --agents out/sweep-team     # a team sweep's trained agents instead

For each UAV count, `paper` with that many UAVs and the FA, every learner of ``DqnConfig.learner``
(central, independent, vdn) trains ``--steps`` UAV decisions with the default recipe as `desim-uav train`
runs it (its held-out evaluations included, one torch thread), ``--repeats`` times, the learners taking
turns within a repeat; the training ratio is the best rate against the central learner's best. Then the
first repeat's policies (and greedy@fa) act for 2 000 slots on each of 5 seeds, taking turns (:func:`slot_costs`):
the acting columns are the policy's own time per slot, the simulation's the whole slot's; then the learned
policies step 10 replications side by side (:func:`side_by_side_costs`, as `evaluate` runs them), printed under
the table. Paired rounds and medians of their ratios are what hold the ratios still on this noisy machine, where
one run of the same command drifts by up to 2x. Prints a markdown table and a list.
"""

from __future__ import annotations

import argparse
import gc
import json
import shutil
import statistics
import tempfile
import time
import tomllib
from pathlib import Path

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


def paired_rounds(policies: dict, rounds: int, measure) -> dict[str, dict[str, float]]:
    """``measure(policy, r)`` -> {name: seconds per slot} for each policy in round r, r = -1 (not counted) ..
    rounds - 1, the policies rotated by r so none always runs first (on a cold cache, or a machine that slows as
    a round goes on). Before each run the collector collects and freezes what exists: otherwise a full collection,
    which walks every object of the process (torch's included), falls on whichever policy is running then and
    adds up to 70 µs to each of its slots. Returns each measure's median over the rounds and, as
    ``<name>/central``, the median of the rounds' ratios to the central learner's."""
    items = list(policies.items())
    seen: dict[str, list[dict[str, float]]] = {name: [] for name in policies}
    for r in range(-1, rounds):
        k = r % len(items)
        for name, policy in items[k:] + items[:k]:
            gc.collect()
            gc.freeze()
            got = measure(policy, r)
            if r >= 0:
                seen[name].append(got)
    gc.unfreeze()
    out: dict[str, dict[str, float]] = {}
    for name, runs in seen.items():
        out[name] = {key: statistics.median(m[key] for m in runs) for key in runs[0]}
        if "central" in seen:
            for key in runs[0]:
                out[name][f"{key}/central"] = statistics.median(
                    m[key] / c[key] for m, c in zip(runs, seen["central"], strict=True))
    return out


def slot_costs(sc, policies: dict, rounds: int = 5, slots: int = 2000) -> dict[str, dict[str, float]]:
    """What each policy costs per slot of one simulation with the FA: ``slot``, the whole simulation's seconds,
    and ``acting``, the policy's own (its ``predict``: each UAV's state, masks and claims, the forward pass, the
    decoding; the rest of a slot is the simulation's own work); round r runs every policy, taking turns, on the
    world of seed 1000 + r, so a round's ratios are paired and a slow minute of the machine falls on all of
    them (:func:`paired_rounds`). The uncounted round (seed 999) warms each policy's memos (the forward pass's
    geometry, the claims), which it keeps from run to run as an evaluation's replications do, so the counted
    rounds meet it warm, not replaying states it has seen."""
    from analysis import simulate

    def measure(policy, r: int) -> dict[str, float]:
        spent = [0.0]
        predict = type(policy).predict

        def timed(self, *args, **kwargs):
            t0 = time.perf_counter()
            out = predict(self, *args, **kwargs)
            spent[0] += time.perf_counter() - t0
            return out

        policy.predict = timed.__get__(policy)
        try:
            t = time.perf_counter()
            simulate(sc, policy, slots=slots, seed=1000 + r, predictor="fa")
            total = time.perf_counter() - t
        finally:
            del policy.predict
        return {"slot": total / slots, "acting": spent[0] / slots}

    return paired_rounds(policies, rounds, measure)


def side_by_side_costs(sc, policies: dict, rounds: int = 5, slots: int = 1000, runs: int = 10) -> dict[str, dict[str, float]]:
    """``slot``, seconds per slot of ``runs`` replications stepped side by side
    (:func:`desim_uav.lockstep.simulate_many`, as `evaluate` runs a learned policy), for each policy, over fresh
    seeds each round (:func:`paired_rounds`)."""
    from desim_uav.lockstep import simulate_many

    def measure(policy, r: int) -> dict[str, float]:
        t = time.perf_counter()
        simulate_many(sc, policy, slots, [2000 + runs * (r + 1) + i for i in range(runs)], predictor="fa")
        return {"slot": (time.perf_counter() - t) / (slots * runs)}

    return paired_rounds(policies, rounds, measure)


LEARNERS = ("central", "independent", "vdn")


def trained_teams(folder: str) -> dict[tuple[int, int], dict[str, Path]]:
    """The run folders under ``folder`` (a sweep's output: its ``agents/``) by (U, training seed), where all
    three learners trained on one scenario. ValueError, naming the folder, for a run that can't be read or two
    runs of one learner, U and seed."""
    from policies.dqn.agent import is_run_dir

    teams: dict[tuple[int, int], dict[str, Path]] = {}
    scenarios: dict[tuple[int, int], set[str]] = {}
    for run in sorted(Path(folder).glob("**/config.json")):
        run = run.parent
        if not is_run_dir(str(run)) or not (run / "scenario.toml").exists():
            continue
        try:
            config = json.loads((run / "config.json").read_text())
            text = (run / "scenario.toml").read_text()
            key = (int(tomllib.loads(text)["uav"]["count"]), int(config["seed"]))
            learner = config.get("learner", "central")
        except (OSError, ValueError, KeyError, TypeError) as e:  # JSON and TOML errors are ValueErrors
            raise ValueError(f"{run}: not a readable run folder ({type(e).__name__}: {e})") from None
        if learner in teams.get(key, {}):
            raise ValueError(f"{run} and {teams[key][learner]}: two {learner} runs of U = {key[0]}, seed {key[1]}; "
                             "give a folder with one of each")
        teams.setdefault(key, {})[learner] = run
        scenarios.setdefault(key, set()).add(text)
    return {k: v for k, v in sorted(teams.items()) if set(v) == set(LEARNERS) and len(scenarios[k]) == 1}


def trained_costs(teams: dict[tuple[int, int], dict[str, Path]]) -> None:
    """``--agents``: the acting costs of trained agents (:func:`slot_costs`, 3 rounds; ``teams``:
    :func:`trained_teams`), U and training seed by U and seed, on the scenario they trained on."""
    from desim_uav.scenario import load_scenario
    from policies import make_policy

    print("| U | training seed | central, µs per slot, acting | independent / central | vdn / central "
          "| central, µs per slot, whole simulation | independent / central | vdn / central |")
    print("| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for (u, seed), runs in teams.items():
        sc = load_scenario(str(runs["central"] / "scenario.toml"))
        c = slot_costs(sc, {k: make_policy(str(runs[k])) for k in LEARNERS}, rounds=3)
        print(f"| {u} | {seed} | {c['central']['acting'] * 1e6:.0f} | {c['independent']['acting/central']:.2f}x | "
              f"{c['vdn']['acting/central']:.2f}x | {c['central']['slot'] * 1e6:.0f} | "
              f"{c['independent']['slot/central']:.2f}x | {c['vdn']['slot/central']:.2f}x |")


def main() -> None:
    from desim_uav.scenario import load_scenario
    from policies import make_policy

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--uavs", default="2,4", help="UAV counts, comma-separated")
    ap.add_argument("--steps", type=int, default=6000, help="UAV decisions per training")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--agents", metavar="DIR", help="instead, the acting costs of the agents a team sweep trained "
                    "(its output folder), by U and training seed")
    args = ap.parse_args()
    torch.set_num_threads(1)
    if args.agents:
        try:
            teams = trained_teams(args.agents)
        except ValueError as e:
            ap.error(f"--agents: {e}")
        if not teams:
            ap.error(f"--agents: no (U, training seed) under {args.agents} has a central, an independent and a vdn "
                     "run trained on one scenario; give a team sweep's output folder (scenarios/sweep_team.toml's)")
        trained_costs(teams)
        return
    learners = LEARNERS
    print("| U | learner | decisions/s in training, each repeat | best / central's best | µs per slot, acting "
          "| / central | µs per slot, whole simulation | / central |")
    print("| ---: | --- | --- | ---: | ---: | ---: | ---: | ---: |")
    notes: list[str] = []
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
            learned = {k: make_policy(f) for k, f in folders.items()}
            cost = slot_costs(sc, {**learned, "greedy": make_policy("greedy")})
            together = side_by_side_costs(sc, learned)
        finally:
            for folder in folders.values():
                shutil.rmtree(folder)
        for learner in (*learners, "greedy"):
            c = cost[learner]
            train = "| |" if learner == "greedy" else (
                f"{' / '.join(f'{x:,.0f}' for x in rates[learner])} | {max(rates[learner]) / max(rates['central']):.2f}x |")
            name = "greedy@fa" if learner == "greedy" else learner
            print(f"| {u} | {name} | {train} {c['acting'] * 1e6:.0f} | {c['acting/central']:.2f}x | "
                  f"{c['slot'] * 1e6:.0f} | {c['slot/central']:.2f}x |")
        notes.append(f"U = {u}, 10 replications side by side, µs per slot: " + ", ".join(
            f"{k} {together[k]['slot'] * 1e6:.0f} ({together[k]['slot/central']:.2f}x)" for k in learners))
    print()
    for line in notes:
        print(f"- {line}")


if __name__ == "__main__":
    main()
