"""Same seed, same bytes; common random numbers across policies, UAV counts and predictors."""

from __future__ import annotations

import numpy as np

from analysis import simulate
from desim_cli.main import main
from desim_uav.scenario import preset
from policies import make_policy, policy_names


def run_json(capsys, *argv) -> str:
    assert main(list(argv)) == 0
    return capsys.readouterr().out


def test_same_seed_same_bytes(capsys):
    argv = ("simulate", "--scenario", "paper", "--policy", "random", "--slots", "1500", "--seed", "4", "--json")
    a = run_json(capsys, *argv)
    b = run_json(capsys, *argv)
    assert a == b and '"ergodic_age"' in a


def test_replications_same_bytes(capsys):
    argv = ("simulate", "-s", "paper", "-p", "greedy", "-n", "800", "--seed", "2", "-r", "3", "--json")
    assert run_json(capsys, *argv) == run_json(capsys, *argv)


def test_different_seed_different_trace():
    a = simulate("paper", make_policy("random"), slots=500, seed=1, full=True).arrays["W"]
    b = simulate("paper", make_policy("random"), slots=500, seed=2, full=True).arrays["W"]
    assert not np.array_equal(a, b)


def test_common_random_numbers_across_policies_and_uav_counts():
    base = preset("paper")
    traces = []
    for u in (1, 2, 5):
        sc = base.override({"uav.count": u})
        for name in policy_names():
            rec = simulate(sc, make_policy(name), slots=1500, seed=11, full=True)
            traces.append((u, name, rec.arrays["S"], rec.arrays["W"]))
    _, _, s0, w0 = traces[0]
    assert w0.any() and s0.any()
    for u, name, s, w in traces[1:]:
        assert np.array_equal(s, s0), (u, name)
        assert np.array_equal(w, w0), (u, name)


def test_policy_stream_is_separate_from_traffic():
    """A policy that draws more numbers from the stream it is given leaves the traffic as it was."""
    from policies.random_walk import RandomWalk

    class MoreDraws(RandomWalk):
        name = "random-more-draws"

        def _predict(self, obs, deterministic):
            self.rng.random(7)  # seven more draws per slot than random walk, before its own
            return super()._predict(obs, deterministic)

    a = simulate("paper", make_policy("random"), slots=700, seed=9, full=True)
    b = simulate("paper", make_policy("random"), slots=700, seed=9, full=True)
    for key in ("S", "W", "A", "served", "battery", "tx_power_w"):
        assert np.array_equal(a.arrays[key], b.arrays[key]), key
    c = simulate("paper", MoreDraws(), slots=700, seed=9, full=True)
    assert not np.array_equal(c.arrays["served"], a.arrays["served"])  # its decisions did shift
    for key in ("S", "W"):
        assert np.array_equal(c.arrays[key], a.arrays[key]), key
