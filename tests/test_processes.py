"""Exact traces of the SimPy processes (SimPy-style: log (name, now), assert the whole log)."""

from __future__ import annotations

import numpy as np
import pytest
import simpy

from analysis import simulate
from desim_uav.errors import PolicyError
from desim_uav.processes.boundary import BoundaryTimeout
from desim_uav.processes.event_chain import EventChain
from desim_uav.scenario import preset
from policies import make_policy
from policies.base import Policy, move_toward


class Scripted(Policy):
    """Test policy: every UAV flies to ``target`` then hovers, always scheduling ``devices[u]``."""

    name = "scripted"

    def __init__(self, target=(2, 0), devices=(0,), moves=None):
        super().__init__()
        self.target, self.devices, self.moves = target, devices, moves

    def _predict(self, obs, deterministic):
        u_n = len(obs.uav_cell)
        a = np.zeros((u_n, 2), dtype=np.int64)
        for u in range(u_n):
            a[u, 0] = self.devices[u] if u < len(self.devices) else -1
            a[u, 1] = self.moves[u] if self.moves is not None else move_toward(obs.uav_cell[u], self.target)
        return a


def test_boundary_events_settle_before_the_controller():
    env = simpy.Environment()
    log = []

    def controller():
        yield env.timeout(1)
        log.append(("controller", env.now))

    def chain():
        yield BoundaryTimeout(env, 1)
        log.append(("boundary", env.now))

    env.process(controller())
    env.process(chain())  # started second, still runs first at t = 1
    env.run()
    assert log == [("boundary", 1), ("controller", 1)]


def test_event_chain_toggles_exactly_after_geometric_holding():
    env = simpy.Environment()
    log = []
    # eps = 1 in both states: holding time is always 1 slot
    ch = EventChain(env, 0, 1.0, 1.0, np.random.default_rng(0), lambda k, s: log.append((k, s, env.now)))
    s0 = ch.state
    env.run(until=4.5)
    assert log == [(0, not s0, 1), (0, s0, 2), (0, not s0, 3), (0, s0, 4)]


def test_event_chain_absorbing_state_never_wakes():
    env = simpy.Environment()
    log = []
    ch = EventChain(env, 0, 0.3, 0.0, np.random.default_rng(0), lambda k, s: log.append(env.now))
    assert ch.state is True  # stationary P(on) = 0.3 / (0.3 + 0) = 1
    env.run(until=1000)
    assert log == [] and ch.toggles == 0


def trip_scenario():
    # 5x5 grid, 100 m cells; paper energy units (0.02 quanta/J): fly 3, hover 5 quanta per slot.
    # Device 0 sits at depot (0, 0) = (-200, -200) m and is always active; device 1 is never served.
    return preset("paper").override(
        {
            "grid.cells": 5,
            "uav.count": 1,
            "uav.battery_j": 2000.0,
            "uav.battery_quanta": 40,
            "devices.count": 2,
            "devices.positions": [[-200.0, -200.0], [200.0, 200.0]],
            "events.count": 1,
            "events.eps_on": [0.5],
            "events.eps_off": [0.0],
            "events.activation": [[1.0], [1.0]],
            "charging.duration_slots": 3,
        }
    )


def test_recharging_trip_exact_trace():
    rec = simulate(trip_scenario(), Scripted(target=(2, 0), devices=(0,)), slots=14, seed=0, full=True)
    a = rec.arrays
    # by hand: fly east twice (3 each), hover (5 each) until Delta - 5 - 3 < 0 before slot 7,
    # then fly home two steps (3 each), charge slots 9-11, take off full at slot 12.
    assert a["battery"][:, 0].tolist() == [37, 34, 29, 24, 19, 14, 9, 6, 3, 3, 3, 3, 37, 34]
    assert a["uav_cell"][:, 0, 0].tolist() == [1, 2, 2, 2, 2, 2, 2, 1, 0, 0, 0, 0, 1, 2]
    assert a["uav_cell"][:, 0, 1].tolist() == [0] * 14
    assert a["mode"][:, 0].tolist() == [0] * 7 + [1, 1] + [2, 2, 2] + [0, 0]
    assert a["cost"][:, 0].tolist() == [3, 3, 5, 5, 5, 5, 5, 3, 3, 0, 0, 0, 3, 3]
    assert rec.meta["recharge_trips"] == [1]
    # direct-to-BS fallback while away: device 0 still delivers, at the BS distance with h_BS
    assert a["direct"][:, 0].tolist() == [False] * 7 + [True] * 5 + [False] * 2
    snr_noise_g0 = 31 * 1e-13 / 1000
    p_bs = snr_noise_g0 * (200**2 + 200**2 + 15**2)
    np.testing.assert_allclose(a["tx_power_w"][7:12, 0], p_bs)
    # in service: horizontal distance from the UAV (after its move) to the device, with h_u
    d2 = [(100 * int(x)) ** 2 for x in a["uav_cell"][:7, 0, 0]]
    np.testing.assert_allclose(a["tx_power_w"][:7, 0], [snr_noise_g0 * (v + 100**2) for v in d2])
    assert a["A"][:, 0].tolist() == [1] * 14  # delivered every slot
    assert a["A"][:, 1].tolist() == list(range(2, 16))  # never served: ages from the initial 1
    assert a["regret"].tolist() == [0] * 14  # one resource, used on an active device


def test_battery_never_strands_a_uav():
    rec = simulate("paper", make_policy("random"), slots=6000, seed=3)
    a = rec.arrays
    assert a["battery"].min() >= 0
    assert sum(rec.meta["recharge_trips"]) > 50
    # every trip ends at a depot: the cell where charging happens is a corner
    m = 10
    charging = a["mode"] == 2
    cells = a["uav_cell"][charging]
    assert np.all(np.isin(cells[:, 0], [0, m]) & np.isin(cells[:, 1], [0, m]))


def two_uavs(**conflicts):
    sc = trip_scenario().override({"uav.count": 2, "uav.battery_j": 10000.0, "uav.battery_quanta": 200})
    return sc.override({f"conflicts.{k}": v for k, v in conflicts.items()})


def test_duplicate_device_first_wins():
    rec = simulate(two_uavs(), Scripted(devices=(0, 0)), slots=5, seed=0, full=True)
    assert rec.arrays["served"].tolist() == [[0, -1]] * 5
    assert rec.meta["duplicate_picks"] == 5


def test_duplicate_device_error():
    with pytest.raises(PolicyError, match="already taken"):
        simulate(two_uavs(duplicate_device="error"), Scripted(devices=(0, 0)), slots=5, seed=0)


def test_off_grid_move_hovers_or_errors():
    # UAV 0 starts at depot (0, 0); west leaves the grid
    rec = simulate(two_uavs(), Scripted(devices=(0, 1), moves=(4, 0)), slots=3, seed=0, full=True)
    assert rec.arrays["uav_cell"][:, 0].tolist() == [[0, 0]] * 3
    assert rec.arrays["cost"][:, 0].tolist() == [5, 5, 5]  # charged as hovering
    assert rec.meta["invalid_moves"] == 3
    with pytest.raises(PolicyError, match="leaves the grid"):
        simulate(two_uavs(off_grid_move="error"), Scripted(devices=(0, 1), moves=(4, 0)), slots=3, seed=0)


def test_bad_action_shape_is_a_policy_error():
    class Bad(Policy):
        name = "bad"

        def _predict(self, obs, deterministic):
            return np.zeros((3, 2), dtype=np.int64)

    with pytest.raises(PolicyError, match="shape"):
        simulate("paper", Bad(), slots=2)


def test_aoi_reset_rules():
    # device 0 silent (p = 0) but always scheduled: "delivery" lets it age, "schedule" resets it
    base = trip_scenario().override({"events.activation": [[0.0], [1.0]]})
    age = simulate(base, Scripted(devices=(0,)), slots=5, full=True).arrays["A"][:, 0]
    assert age.tolist() == [2, 3, 4, 5, 6]
    lit = simulate(base.override({"aoi.reset": "schedule"}), Scripted(devices=(0,)), slots=5, full=True)
    assert lit.arrays["A"][:, 0].tolist() == [1] * 5
    # and regret: one resource on a silent device while device 1 is active and unserved
    assert lit.arrays["regret"].tolist() == [1] * 5


def test_an_idle_uav_is_regret_while_an_active_device_waits():
    # device 1 always active (p = 1), the one UAV idles: a wasted resource and a missed device each slot
    base = trip_scenario().override({"events.activation": [[0.0], [1.0]]})
    idle = simulate(base, Scripted(devices=(-1,)), slots=5, full=True)
    assert idle.arrays["regret"].tolist() == [1] * 5
    literal = simulate(base.override({"reward.idle_regret": False}), Scripted(devices=(-1,)), slots=5, full=True)
    assert literal.arrays["regret"].tolist() == [0] * 5
    # the records differ only there
    for key in ("A", "served", "battery", "uav_cell", "power_sum_w"):
        np.testing.assert_array_equal(idle.arrays[key], literal.arrays[key])


def test_records_are_consistent():
    rec = simulate("paper", make_policy("greedy"), slots=2000, seed=5, full=True)
    a = rec.arrays
    np.testing.assert_allclose(a["power_sum_w"], a["tx_power_w"].sum(axis=1))
    np.testing.assert_array_equal(a["aoi_sum"], a["A"].sum(axis=1))
    np.testing.assert_array_equal(a["active_count"], a["W"].sum(axis=1))
    served = a["served"]
    delivered = [
        sum(1 for d in row if d >= 0 and a["W"][t, d]) for t, row in enumerate(served)
    ]
    assert a["deliveries"].tolist() == delivered
    # A resets exactly where a delivery happened
    for t in range(1, 2000):
        for d in served[t]:
            if d >= 0 and a["W"][t, d]:
                assert a["A"][t, d] == 1


def test_traffic_blocks_grow_without_changing_the_draws():
    """DeviceTraffic reads its stream in growing blocks (64, 128, ... 1024 rows); W(t) is the same as
    comparing one big block of the same stream with q, slot by slot."""
    import numpy as np

    from desim_uav.processes.traffic import DeviceTraffic

    p = np.array([[0.3, 0.9], [0.6, 0.1], [0.5, 0.5]])
    tr = DeviceTraffic(p, 2, np.random.default_rng(11))
    tr.set_event(0, True)
    got = [tr.draw_list()[0] for _ in range(3000)]
    ref = np.random.default_rng(11).random((3000, 3)) < tr.q
    assert np.array_equal(np.array(got), ref)
    assert tr._block.shape[0] == DeviceTraffic.BLOCK  # it reached the full block size
    many = np.full((DeviceTraffic.LIST_LIMIT + 2, 1), 0.4)  # beyond LIST_LIMIT: the numpy path
    tr = DeviceTraffic(many, 1, np.random.default_rng(12))
    tr.set_event(0, True)
    got = [tr.draw_list()[0] for _ in range(300)]
    assert np.array_equal(np.array(got), np.random.default_rng(12).random((300, many.shape[0])) < tr.q)


def test_the_records_scenario_text_is_cached_per_scenario_object():
    from desim_uav.scenario import dump_toml, load_scenario
    from desim_uav.simulation import _scenario_toml

    a, b = load_scenario("paper"), load_scenario("paper").override({"grid.cells": 9})
    assert _scenario_toml(a) == dump_toml(a, with_docs=False)
    assert _scenario_toml(a) is _scenario_toml(a)  # a hit
    assert _scenario_toml(b) == dump_toml(b, with_docs=False) != _scenario_toml(a)  # another object, its own text
