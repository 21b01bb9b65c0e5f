"""Replications in lockstep (desim_uav.lockstep): the same records as one run at a time, batched decisions."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("gymnasium")

from analysis import simulate  # noqa: E402
from analysis.experiment import run_replications  # noqa: E402
from desim_uav import lockstep  # noqa: E402
from desim_uav.lockstep import batches, simulate_many  # noqa: E402
from desim_uav.scenario import preset  # noqa: E402
from desim_uav.simulation import Simulation, policy_context  # noqa: E402
from desim_uav.world import build_world  # noqa: E402
from policies.dqn.agent import DqnPolicy  # noqa: E402
from policies.dqn.config import DqnConfig  # noqa: E402
from policies.dqn.train import train  # noqa: E402
from policies.registry import make_policy  # noqa: E402

SMALL = {"grid.cells": 7, "devices.count": 5}


@pytest.fixture(scope="module")
def agent(tmp_path_factory):
    """A per-device DQN with weights far from uniform (1 500 steps of `tuned`, about 2 s)."""
    run = tmp_path_factory.mktemp("lockstep") / "run"
    cfg = DqnConfig.from_recipe("tuned", total_timesteps=1500, update={"learning_starts": 200}, eval=None)
    train(preset("paper").override(SMALL), "fa", cfg, run)
    return DqnPolicy.load(run)


def _same(a, b) -> bool:
    return a.arrays.keys() == b.arrays.keys() and all(np.array_equal(a.arrays[k], b.arrays[k]) for k in a.arrays)


@pytest.mark.parametrize("n_seeds", [3, lockstep.MAX_BATCH + 2])  # one batch; two, the second of 2
def test_lockstep_records_equal_one_run_at_a_time(agent, n_seeds):
    sc = preset("paper").override(SMALL)
    seeds = list(range(40, 40 + n_seeds))
    assert batches(agent)
    seen = []
    many = simulate_many(sc, agent, 150, seeds, progress=seen.append)
    alone = [simulate(sc, agent, 150, seed=s) for s in seeds]
    assert all(_same(a, b) for a, b in zip(alone, many, strict=True))
    assert [r.meta["seed"] for r in many] == seeds
    assert many[0].meta["predictor"] == "fa"  # the agent's own predictor, as simulate gives it
    assert seen[-1] == 150 * n_seeds  # progress ends at every slot of every replication
    # the runs differ from each other, so equal records are not equal by construction
    assert not np.array_equal(many[0].arrays["served"], many[1].arrays["served"])


def test_a_replications_record_does_not_depend_on_the_batch_it_runs_in(tmp_path):
    """`paper`, ten runs of 2 000 slots side by side, then three of the seeds alone: the same records. (Scored in float32, a state's Q-values round differently in a batch of 110 rows than of 11, and a
    near-tied argmax flipped in these runs; the policy scores in float64.)"""
    train("paper", "fa", DqnConfig.from_recipe("tuned", total_timesteps=3000, eval=None), tmp_path / "run")
    agent = DqnPolicy.load(tmp_path / "run")
    seeds = list(range(1000, 1010))
    ten = simulate_many(preset("paper"), agent, 2000, seeds)
    assert all(_same(a, simulate("paper", agent, 2000, seed=s)) for a, s in zip(ten[:3], seeds[:3], strict=True))


def test_a_batch_of_observations_gets_the_actions_of_each_alone(agent):
    sc = preset("paper").override(SMALL)
    sims = [Simulation(build_world(sc, s), make_policy("random"), 50) for s in (1, 2, 3, 4)]
    agent.reset(seed=1, context=policy_context(sims[0].world))  # whatever ran before on this worker
    observations = [sim.start() for sim in sims]
    for _ in range(20):  # drive the worlds apart with random actions, then compare at each slot
        together = agent.predict_batch(observations)
        for sim, obs, action in zip(sims, observations, together, strict=True):
            np.testing.assert_array_equal(action, agent.predict(obs)[0])
            sim.act(action)
        observations = [sim.observation for sim in sims]


def test_policies_that_draw_from_their_own_stream_run_one_at_a_time():
    sc = preset("paper").override(SMALL)
    rw = make_policy("random")
    assert not batches(rw)
    many = simulate_many(sc, rw, 100, [5, 6])
    assert all(_same(a, simulate(sc, rw, 100, seed=s)) for a, s in zip(many, (5, 6), strict=True))


def test_replications_of_an_agent_are_those_of_its_seeds_alone(agent, tmp_path):
    sc = preset("paper").override(SMALL)
    out = run_replications(sc, agent, 120, 7, 3)
    alone = [run_replications(sc, agent, 120, 7 + r, 1) for r in range(3)]
    assert [r["mean_reward"] for r in out["replications"]] == [a["mean_reward"] for a in alone]
