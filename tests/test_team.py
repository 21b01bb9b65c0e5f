"""The decentralised learners (learner = "independent" | "vdn", policies/dqn/team.py): the parallel env they
train on, the conflict rule both agents meet, VDN's sampling and loss, resume, and that they learn."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("pettingzoo")

from analysis import simulate  # noqa: E402
from desim_uav.envs.features import Claims, StateLayout, encode_action, hand_off, nearest_uav  # noqa: E402
from desim_uav.envs.pz_env import UavAoIParallelEnv  # noqa: E402
from desim_uav.scenario import load_scenario  # noqa: E402
from policies import make_policy  # noqa: E402
from policies.dqn import checkpoint  # noqa: E402
from policies.dqn.agent import DqnPolicy  # noqa: E402
from policies.dqn.config import DqnConfig  # noqa: E402
from policies.dqn.replay import ReplayBuffer  # noqa: E402
from policies.dqn.team import TeamEnv  # noqa: E402
from policies.dqn.train import train  # noqa: E402
from policies.dqn.update import td_loss  # noqa: E402

TINY = str(Path(__file__).resolve().parents[1] / "scenarios" / "tiny.toml")


def short(learner: str, steps: int = 1200, **settings) -> DqnConfig:
    """The default recipe, short: held-out selection on one 100-slot run every 400 steps."""
    settings = {"update": {"learning_starts": 200}, "eval": {"every": 400, "episodes": 1, "slots": 100}, **settings}
    return DqnConfig.from_recipe("tuned", total_timesteps=steps, horizon=60, seed=4, learner=learner, **settings)


def test_claims_by_hand_nearest_uav_then_the_likely_active_devices_handed_off():
    """UAVs at (0, 0), (4, 0), (2, 0). Nearest: device 0 at (1, 0) is 1 from UAVs 0 and 2: UAV 0's (the lower
    index); device 1 at (3, 1), 2 from UAVs 1 and 2: UAV 1's; device 2 at (2, 3): UAV 2's (3 against 5); device 3
    at (4, 4): UAV 1's. With devices 0, 1 and 3 likely active, UAV 2 owns none of them and UAV 1 owns two: UAV 2
    takes the nearer of those to it, device 1 (2 against 6)."""
    uavs, devices = [(0, 0), (4, 0), (2, 0)], [(1, 0), (3, 1), (2, 3), (4, 4)]
    nearest = nearest_uav(uavs, devices)
    assert nearest.tolist() == [0, 1, 2, 1]
    assert nearest_uav([(5, 5)], devices).tolist() == [0, 0, 0, 0]  # one UAV: every device its own
    dist = np.array([[1, 4, 5, 8], [3, 2, 5, 4], [1, 2, 3, 6]])
    assert hand_off(nearest, dist, [0.9, 0.9, 0.1, 0.9]).tolist() == [0, 2, 2, 1]
    assert hand_off(nearest, dist, [0.2, 0.3, 0.1, 0.4]).tolist() == [0, 1, 2, 1]  # none likely active: nearest
    assert hand_off(nearest, dist, [0.9, 0.1, 0.1, 0.9]).tolist() == [0, 1, 2, 1]  # each owner has one: kept
    assert hand_off(np.array([0, 0, 0, 0]), dist, [0.5] * 4).tolist() == [2, 1, 0, 0]  # UAV 1 takes 1, then UAV 2 takes 0
    assert nearest.tolist() == [0, 1, 2, 1]  # left as it was
    lay = StateLayout(4, 3)
    states, masks = np.zeros((3, lay.size), np.float32), np.ones((3, 25), np.int8)
    states[:, lay.prob] = [0.9, 0.9, 0.1, 0.9]
    claims = Claims(devices, 5)
    assert claims.owners(uavs, [0.9, 0.9, 0.1, 0.9]).tolist() == [0, 2, 2, 1]
    claims.leave(states, masks, lay, uavs)
    assert states[:, lay.taken].tolist() == [[0, 1, 1, 1], [1, 1, 1, 0], [1, 0, 0, 1]]
    assert masks[2].reshape(5, 5).min(1).tolist() == [1, 0, 1, 1, 0]  # nobody, then devices 0..3
    assert masks.reshape(3, 5, 5).min(2).sum(0)[1:].tolist() == [1, 1, 1, 1]  # each device open to one UAV

    def left(prob, cells=uavs):  # a fresh slot's states and masks after the claims
        s, m = np.zeros((3, lay.size), np.float32), np.ones((3, 25), np.int8)
        s[:, lay.prob] = prob
        claims.leave(s, m, lay, cells)
        return s[:, lay.taken].tolist(), m.tolist()

    # the owners kept per (cells, likely-active set): the same set gives the same claims, another set others
    assert left([0.9, 0.9, 0.1, 0.9]) == (states[:, lay.taken].tolist(), masks.tolist())
    assert left([0.6, 0.5, 0.4, 1.0]) == left([0.9, 0.9, 0.1, 0.9])
    assert left([0.2, 0.3, 0.1, 0.4])[0] == [[0, 1, 1, 1], [1, 0, 1, 0], [1, 1, 0, 1]]  # nearest: [0, 1, 2, 1]
    # UAVs 0 and 1 swapped: nearest [1, 0, 2, 0] (device 0 ties UAVs 1 and 2), UAV 2 takes device 1 from UAV 0
    assert left([0.9, 0.9, 0.1, 0.9], [(4, 0), (0, 0), (2, 0)])[0] == [[1, 1, 1, 0], [0, 1, 1, 1], [1, 0, 0, 1]]
    # kept for another run only on the same layout
    assert claims.serves(devices, 5) and not claims.serves(devices, 6) and not claims.serves(devices[::-1], 5)


def test_one_uav_team_learners_are_the_central_learner(tmp_path):
    """With U = 1 a slot is one decision, so both decentralised learners draw, store and learn exactly as the
    central one: the same weights bit for bit, and the same held-out evaluations."""
    sc = load_scenario("paper").override({"uav.count": 1, "grid.cells": 7, "devices.count": 5})
    for learner in ("central", "independent", "vdn"):
        train(sc, "fa", short(learner), tmp_path / learner)
    ref = checkpoint.load(tmp_path / "central")
    for learner in ("independent", "vdn"):
        ck = checkpoint.load(tmp_path / learner)
        for (k, a), b in zip(ref["q"].items(), ck["q"].values(), strict=True):
            assert torch.equal(a, b), (learner, k)
        assert (tmp_path / learner / "eval.csv").read_text() == (tmp_path / "central" / "eval.csv").read_text()


@pytest.mark.parametrize("learner", ["independent", "vdn"])
def test_team_resume_is_bit_identical(tmp_path, learner):
    cfg = short(learner, checkpoints=3)
    train("paper", "fa", cfg, tmp_path / "a")
    train("paper", "fa", cfg, tmp_path / "b", stop_after=500)  # past the first checkpoint (step 400)
    assert checkpoint.load(tmp_path / "b")["step"] == 480  # the first episode end after 400 (60 slots x 2 UAVs)
    assert train("paper", "fa", cfg, tmp_path / "b").resumed_from == 480
    for (k, a), b in zip(checkpoint.load(tmp_path / "a")["q"].items(), checkpoint.load(tmp_path / "b")["q"].values(),
                         strict=True):
        assert torch.equal(a, b), k
    assert (tmp_path / "a" / "eval.csv").read_text() == (tmp_path / "b" / "eval.csv").read_text()


def test_the_conflict_rule_is_what_both_agents_of_a_duplicate_pick_see():
    """Two agents pick device 3: under first_wins uav_0 serves and uav_1 idles, which is the slot where uav_1
    picked nobody (same moves): the same team reward for both agents, the same next observations."""
    dup, alone = UavAoIParallelEnv(scenario="paper", horizon=20), UavAoIParallelEnv(scenario="paper", horizon=20)
    dup.reset(seed=11)
    alone.reset(seed=11)
    for _ in range(5):
        obs_d, rew_d, *_ = dup.step({"uav_0": encode_action(3, 0), "uav_1": encode_action(3, 0)})
        obs_a, rew_a, *_ = alone.step({"uav_0": encode_action(3, 0), "uav_1": encode_action(-1, 0)})
        assert rew_d["uav_0"] == rew_d["uav_1"] == rew_a["uav_0"] == rew_a["uav_1"]
        for agent in obs_d:
            assert np.array_equal(obs_d[agent], obs_a[agent])


def test_team_agents_never_pick_one_device_twice_so_strict_conflicts_train_and_run(tmp_path):
    """Under conflicts.duplicate_device = "error" a duplicate pick would stop the simulation; the claims leave
    every device to one UAV, so a decentralised learner trains (exploring) and its policy runs."""
    strict = load_scenario("paper").override({"conflicts.duplicate_device": "error"})
    train(strict, "fa", short("independent", steps=600, eval=None), tmp_path / "run")
    rec = simulate(strict, make_policy(str(tmp_path / "run")), slots=200, seed=3, predictor="fa")
    assert rec.meta["duplicate_picks"] == 0


def test_parallel_env_api_with_render_mode_and_the_local_view():
    """PettingZoo's parallel API test with frames on; under observation.view = "local" an agent keeps its own
    Delta and away flag and sees 0 for the other UAVs', and everything else as the global view."""
    from pettingzoo.test import parallel_api_test

    env = UavAoIParallelEnv(scenario="paper", horizon=30, render_mode="rgb_array")
    parallel_api_test(env, num_cycles=40)
    env.reset(seed=2)
    assert env.render().ndim == 3
    glob = UavAoIParallelEnv(scenario="paper", horizon=100)
    local = UavAoIParallelEnv(scenario=load_scenario("paper").override({"observation.view": "local"}), horizon=100)
    lay = StateLayout(10, 2)
    for e in (glob, local):
        e.reset(seed=5)
    withheld = 0.0  # what the global view showed of the other UAV's away flag
    for _ in range(60):  # long enough for the UAVs to fly to their depots and back (away is 1 for a while)
        joint = {a: encode_action(-1, 1 + i) for i, a in enumerate(glob.agents)}
        og, *_ = glob.step(joint)
        ol, *_ = local.step(joint)
        for i, agent in enumerate(og):
            other = 1 - i
            keep = np.ones(lay.size, bool)
            keep[[lay.delta.start + other, lay.away.start + other]] = False
            assert np.array_equal(og[agent][keep], ol[agent][keep])
            assert ol[agent][lay.delta.start + other] == ol[agent][lay.away.start + other] == 0.0
            assert og[agent][lay.delta.start + other] > 0 or og[agent][lay.away.start + other] == 1
            withheld += og[agent][lay.away.start + other]
    assert withheld > 0


def test_vdn_samples_whole_slots_and_trains_the_sum_of_the_uavs_q():
    """Slots of U rows come out whole; the VDN loss is 0 exactly where sum_u Q(s_u, a_u) equals the team target
    r + discount sum_u max Q(s'_u) worked out by hand, and not at the per-row (independent) targets."""
    from policies.dqn.network import QNetwork

    mem = ReplayBuffer(12, 4, 3, group=2)
    for i in range(18):  # past the capacity: the ring wraps at a slot's boundary
        mem.add(np.full(4, i, np.float32), i % 3, float(i // 2), np.full(4, i + 1, np.float32), 0.5, np.ones(3, bool))
    s, a, r, s2, disc, m2 = mem.sample(200, np.random.default_rng(0))
    assert s.shape == (200, 4) and set(s[:, 0].tolist()) == set(range(6, 18))  # every kept row, whole slots only
    first = s[::2, 0]
    assert torch.equal(s[1::2, 0], first + 1) and torch.all(first % 2 == 0)  # (2k, 2k + 1): one slot's rows
    assert torch.equal(r[::2], r[1::2])  # a slot's rows carry its one team reward
    with pytest.raises(ValueError, match="multiple"):
        ReplayBuffer(11, 4, 3, group=2)
    torch.manual_seed(0)
    net = QNetwork(4, 3, hidden=(8,))
    with torch.no_grad():
        team_q = net(s).gather(1, a[:, None])[:, 0].reshape(-1, 2).sum(1)
        boot = net(s2).max(1).values.reshape(-1, 2).sum(1)
    r_team = torch.repeat_interleave(team_q - disc[::2] * boot, 2)  # each slot's reward: its target is its team Q
    at_target = (s, a, r_team, s2, disc, m2)
    assert float(td_loss(net, net, at_target, group=2).detach()) == pytest.approx(0.0, abs=1e-10)
    assert float(td_loss(net, net, at_target).detach()) > 1e-4  # the independent learner's per-row targets differ


@pytest.mark.parametrize("view", ["global", "local"])
def test_a_team_policy_decides_in_the_simulator_as_its_agents_did_in_training(tmp_path, view):
    """A decentralised run folder acts with every UAV at once: its record equals the env it trained on
    (:class:`TeamEnv`: the parallel env, each UAV leaving the devices the claims give another UAV to it) stepped with
    each agent's argmax over its own valid actions, slot by slot, in either view, with no duplicate pick; a
    local-view agent keeps its view on a scenario that says otherwise."""
    trained = load_scenario("paper").override({"observation.view": view})
    train(trained, "fa", short("vdn", steps=600, eval=None), tmp_path / "run")
    policy = make_policy(str(tmp_path / "run"))
    assert isinstance(policy, DqnPolicy) and policy.simultaneous and policy.view == view
    env = TeamEnv(trained, "fa", horizon=40, reward_parts=False)
    states, info = env.reset(seed=9)
    rec = simulate("paper", policy, slots=40, seed=env.pz.core.sim.world.seed, predictor="fa", full=True)
    served, done = [], False
    while not done:
        q = policy.q_values(states)
        q[info["action_mask"] == 0] = -np.inf
        joint = q.argmax(1)
        served.append(joint // 5 - 1)
        states, _, _, done, info = env.step(joint)
    picked = np.array(served)
    assert np.array_equal(rec.arrays["served"], picked)
    assert not np.any((picked[:, 0] == picked[:, 1]) & (picked[:, 0] >= 0))
    # benchmarks/team_waste.py reads the owners of every slot: each served device is its server's
    from benchmarks.team_waste import owners_of

    rec, owners = owners_of(load_scenario("paper"), policy, 40, env.pz.core.sim.world.seed)
    assert owners.shape == (40, 10) and np.array_equal(rec.arrays["served"], picked)
    assert all(owners[t][d] == u for t, row in enumerate(picked) for u, d in enumerate(row) if d >= 0)
    # side by side (one forward pass for every run's every UAV) each record is the one-at-a-time record
    from desim_uav.lockstep import simulate_many

    sc = load_scenario("paper")
    together = simulate_many(sc, policy, 60, [3, 4, 5], predictor="fa")
    for seed, rec in zip([3, 4, 5], together, strict=True):
        alone = simulate(sc, policy, slots=60, seed=seed, predictor="fa")
        assert np.array_equal(rec.arrays["served"], alone.arrays["served"]), seed


@pytest.mark.slow
@pytest.mark.parametrize("learner", ["independent", "vdn"])
def test_team_learners_beat_random_walk_on_a_small_case(tmp_path, learner):
    """4 000 steps on the tiny case with two UAVs (genie): reward above random walk's, paired over evaluation
    seeds, the default recipe's other settings unchanged."""
    from analysis.confidence import t_interval
    from desim_uav.metrics import summarize

    sc = load_scenario(TINY).override({"uav.count": 2})
    cfg = DqnConfig.from_recipe("tuned", total_timesteps=4000, horizon=100, seed=0, learner=learner, eval=None)
    train(sc, "genie", cfg, tmp_path / "run")
    team = make_policy(str(tmp_path / "run"))

    def reward(policy, seed):
        return summarize(simulate(sc, policy, slots=1000, seed=seed, predictor="genie"))["mean_reward"]

    diff = [reward(team, s) - reward(make_policy("random"), s) for s in range(100, 104)]
    assert t_interval(diff, 0.99).low > 0, diff


def test_policies_lists_every_learned_family_and_what_feeds_it(capsys):
    from analysis.sweep.training import FAMILIES
    from desim_cli.main import LEARNED_DOCS, main

    assert set(LEARNED_DOCS) == set(FAMILIES)
    assert main(["policies"]) == 0
    out = capsys.readouterr().out
    for family in FAMILIES:
        line = next(x for x in out.splitlines() if x.startswith(f"{family}@P "))
        assert line.split()[1] == "P" and LEARNED_DOCS[family] in line


def test_a_team_run_stops_at_its_step_count_when_a_slot_would_pass_it(tmp_path):
    """55 decisions with 3 UAVs: the last slot's third decision is not learned from, so the run ends at step 55
    and the falling learning rate never goes below 0."""
    sc = load_scenario("paper").override({"uav.count": 3})
    cfg = short("independent", steps=55, eval=None, update={"learning_starts": 0, "train_frequency": 8})
    res = train(sc, "fa", cfg, tmp_path / "run")
    ck = checkpoint.load(tmp_path / "run")
    assert res.steps == ck["step"] == 55 and ck["optimizer"]["lr"] >= 0


def test_the_study_table_in_reproduction_is_what_team_study_renders_from_the_committed_run():
    from benchmarks.team_study import render

    root = Path(__file__).resolve().parents[1]
    text = (root / "docs" / "REPRODUCTION.md").read_text()
    begin, end = "<!-- study:team begin -->\n", "<!-- study:team end -->"
    block = text[text.index(begin) + len(begin):text.index(end)]
    assert block == render(root / "docs" / "studies" / "team" / "results.csv")
    rows = [line for line in block.splitlines()[2:] if line.startswith("| 1 | drl")]
    assert len(rows) == 3 and len({tuple(row.split("|")[3:8]) for row in rows}) == 1  # U = 1: one learner, three names
    for name, results in (("team-120k", "results_120k.csv"), ("team-u2", "results_u2.csv")):
        begin, end = f"<!-- study:{name} begin -->\n", f"<!-- study:{name} end -->"
        block = text[text.index(begin) + len(begin):text.index(end)]
        assert block == render(root / "docs" / "studies" / "team" / results)


def test_vdn_decomposed_loss_trains_each_part_of_the_team_sum():
    """Reward decomposition under VDN: the team's part c is sum_u Q_c(s_u, a_u), its target r_c + discount
    sum_u Q_c(s'_u, a*_u), a*_u each UAV's own argmax of the whole Q. Per-part rewards set to the team parts
    less the discounted bootstrap (computed here UAV by UAV, from single states) make the loss 0; the same
    batch read row by row (the independent learner's targets) does not."""
    from policies.dqn.device_network import DeviceQNetwork
    from policies.dqn.update import td_loss_decomposed

    torch.manual_seed(1)
    d, u = 3, 2
    net = DeviceQNetwork(d, u, width=8, device_cells=np.array([[0, 1], [2, 3], [4, 0]]), grid_cells=5, decomposed=True)
    lay = StateLayout(d, u)
    s, s2 = torch.rand(4, lay.size), torch.rand(4, lay.size)  # two slots of two UAVs
    s[:, lay.turn] = s2[:, lay.turn] = torch.tensor([[1.0, 0.0], [0.0, 1.0]] * 2)
    a = torch.tensor([5, 11, 3, 17])
    disc = torch.tensor([0.9, 0.9, 0.0, 0.0])
    m2 = torch.ones(4, 5 * (d + 1), dtype=torch.int8)
    m2[1, 5:10] = 0  # UAV 1's first device is not valid in s'
    with torch.no_grad():
        parts = [net.parts(s[i : i + 1], a[i : i + 1])[0] for i in range(4)]
        boot = []
        for i in range(4):
            q2 = net(s2[i : i + 1])[0]
            q2[m2[i] == 0] = -torch.inf
            boot.append(net.parts(s2[i : i + 1], q2.argmax()[None])[0])
    team = [parts[0] + parts[1], parts[2] + parts[3]]
    team_boot = [boot[0] + boot[1], boot[2] + boot[3]]
    r_slot = [team[k] - disc[2 * k] * team_boot[k] for k in range(2)]
    r_parts = torch.stack([r_slot[0], r_slot[0], r_slot[1], r_slot[1]])
    batch = (s, a, r_parts.sum(1), s2, disc, m2, r_parts)
    assert float(td_loss_decomposed(net, net, batch, group=2).detach()) == pytest.approx(0.0, abs=1e-8)
    assert float(td_loss_decomposed(net, net, batch).detach()) > 1e-4


def test_team_waste_counts_each_uav_slot_once_by_hand():
    """Devices 0 and 2 are UAV 0's, device 1 UAV 1's. Slot 0: both deliver. Slot 1: device 0 active, UAV 0 idles
    (its own device left), UAV 1 takes the silent device 2 (the unserved one is UAV 0's). Slot 2: nothing active,
    both wasted with nothing left."""
    from benchmarks.team_waste import breakdown

    W = np.array([[1, 1, 0], [1, 0, 0], [0, 0, 0]])
    served = np.array([[0, 1], [-1, 2], [2, -1]])
    got = breakdown(W, served, np.array([[0, 1, 0]] * 3))
    assert got.tolist() == pytest.approx([2 / 3, 2 / 3, 1 / 3, 1 / 3]) and got.sum() == pytest.approx(2)


def test_team_cost_finds_each_full_team_of_a_sweep_and_names_a_bad_run(tmp_path):
    """benchmarks/team_cost.py --agents: run folders grouped by (U, training seed), only where all three learners
    trained on one scenario; an unreadable run, or two runs of one learner, U and seed, is a ValueError naming it."""
    from benchmarks.team_cost import trained_teams

    def run(name, learner, seed, uavs):
        d = tmp_path / name
        d.mkdir()
        (d / "policy.pt").write_bytes(b"")
        (d / "config.json").write_text(json.dumps({"learner": learner, "seed": seed}))
        (d / "scenario.toml").write_text(f'base = "paper"\n[uav]\ncount = {uavs}\n')
        return d

    made = {k: run(k, k, 0, 4) for k in ("central", "independent", "vdn")}
    run("lone", "vdn", 1, 4)  # seed 1 has no central or independent run
    assert trained_teams(str(tmp_path)) == {(4, 0): made}
    twin = run("twin", "vdn", 0, 4)
    with pytest.raises(ValueError, match="two vdn runs of U = 4, seed 0"):
        trained_teams(str(tmp_path))
    (twin / "config.json").write_text("{")
    with pytest.raises(ValueError, match="twin: not a readable run folder"):
        trained_teams(str(tmp_path))
