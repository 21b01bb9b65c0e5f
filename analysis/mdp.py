"""The exact MDP optimum of a small instance, by value iteration (Sec. V-A's MDP, solved exactly).

Assumptions that make the state finite and fully observed:

* one UAV (U = 1) on a small grid;
* memoryless traffic, eps_k^1 + eps_k^0 = 1 for every event, so S(t) is
  i.i.d. over slots and W(t) carries everything the hidden events could say
  about the future;
* the agent sees W(t) (genie information), as genie-DRL does;
* a battery so large that no recharging trip happens within the horizon
  (validated: the instance is rejected if a trip could start within
  ``horizon`` slots);
* AoI resets on delivery (the default ``aoi.reset``), off-grid moves hover.

State (A(t-1) in {1..A_max}^D, the UAV's cell, W(t) in {0,1}^D); action
(device or none, move); reward r(t) of eq. (reward_function) in the
scenario's power unit. Bellman (eq. (opt_action_value_2)):

    Q(s, a) = r(s, a) + gamma * sum_W' P(W') V(A'(s, a), cell'(s, a), W'),
    V(s) = max_a Q(s, a).

The expectation over W' does not depend on the current W, so each sweep
costs one (A, cell) x W' contraction plus a gather over (s, a).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from desim_uav.errors import DesimError
from desim_uav.model.aoi import regret
from desim_uav.model.grid import MOVES
from desim_uav.model.reward import power_in_reward_unit, regret_weight
from desim_uav.model.traffic import activation_probability, state_bits, stationary_on
from desim_uav.observation import Observation
from desim_uav.scenario import Scenario
from desim_uav.world import build_world
from policies.base import Policy


@dataclass
class MdpSolution:
    """V*, the optimal action per state, and how to index states."""

    values: np.ndarray  # (nA, ncell, nW)
    actions: np.ndarray  # (nA, ncell, nW) index into ``action_list``
    action_list: list[tuple[int, int]]
    p_w: np.ndarray  # (nW,) joint law of W(t)
    a_max: int
    n_devices: int
    cells: int
    gamma: float
    sweeps: int

    def a_index(self, aoi) -> int:
        idx = 0
        for a in aoi:
            idx = idx * self.a_max + (int(a) - 1)
        return idx

    def w_index(self, w) -> int:
        return sum(int(bool(v)) << d for d, v in enumerate(w))

    def start_value(self, start_cell: tuple[int, int], initial_aoi: int = 1) -> float:
        """E_W[V*(A = initial, start cell, W)]: the optimal discounted return from slot 0."""
        a = self.a_index([initial_aoi] * self.n_devices)
        c = start_cell[0] * self.cells + start_cell[1]
        return float(self.p_w @ self.values[a, c])


def _joint_w(world) -> np.ndarray:
    """P(W = w) under memoryless traffic: sum_S pi(S) prod_d q_d(S)^w_d (1 - q_d(S))^(1 - w_d)."""
    k, d = world.n_events, world.n_devices
    pi = stationary_on(world.eps_on, world.eps_off)
    out = np.zeros(1 << d)
    for s in itertools.product((0, 1), repeat=k):
        ps = np.prod([pi[j] if s[j] else 1 - pi[j] for j in range(k)])
        q = activation_probability(np.array(s), world.activation)
        for wi in range(1 << d):
            bits = [(wi >> j) & 1 for j in range(d)]
            out[wi] += ps * np.prod([q[j] if bits[j] else 1 - q[j] for j in range(d)])
    return out


def solve(scenario: Scenario, gamma: float = 0.99, tol: float = 1e-8, max_sweeps: int = 20_000, horizon: int = 5_000) -> MdpSolution:
    """Value iteration on the instance described in the module docstring."""
    world = build_world(scenario)
    sc = world.scenario
    if world.n_uavs != 1:
        raise DesimError(f"the exact MDP supports one UAV; uav.count is {world.n_uavs}")
    if not np.allclose(world.eps_on + world.eps_off, 1.0):
        raise DesimError("the exact MDP needs memoryless traffic: eps_on + eps_off = 1 for every event")
    if sc.aoi.reset != "delivery":
        raise DesimError("the exact MDP assumes aoi.reset = 'delivery'")
    costs = world.costs
    if costs.max_service * horizon + (world.cells - 1) * costs.fly * 2 > sc.uav.battery_quanta:
        raise DesimError(f"the battery could run low within {horizon} slots; raise uav.battery_j/battery_quanta")
    d, n, amax = world.n_devices, world.cells, sc.aoi.a_max
    if amax**d * n * n * (1 << d) > 2_000_000:
        raise DesimError(f"the state space ({amax}^{d} x {n * n} x 2^{d}) is too large for value iteration")

    actions = [(dev, mv) for dev in range(-1, d) for mv in range(5)]
    n_a, n_cell, n_w = amax**d, n * n, 1 << d
    aoi = np.array(list(itertools.product(range(1, amax + 1), repeat=d)))  # (n_a, d), row = a_index order
    radix = amax ** np.arange(d - 1, -1, -1)
    wbits = state_bits(d).astype(bool)  # (n_w, d)
    r = sc.reward
    regret_w = regret_weight(r.zeta2, r.regret_per_device, d)
    power_w = world.power_uav  # (d, n, n)

    # next (A, cell) index and reward for every (A, cell, W, action)
    next_ac = np.zeros((n_a, n_cell, n_w, len(actions)), dtype=np.int64)
    reward = np.zeros((n_a, n_cell, n_w, len(actions)))
    for ci in range(n_cell):
        x, y = divmod(ci, n)
        for ai, (dev, mv) in enumerate(actions):
            nx, ny = x + int(MOVES[mv, 0]), y + int(MOVES[mv, 1])
            if not (0 <= nx < n and 0 <= ny < n):
                nx, ny = x, y  # off the grid: hover (conflicts.off_grid_move = "hover")
            nci = nx * n + ny
            for wi in range(n_w):
                w = wbits[wi]
                deliver = dev >= 0 and w[dev]
                a_next = np.minimum(aoi + 1, amax)
                if deliver:
                    a_next[:, dev] = 1
                p = float(power_w[dev, nx, ny]) if deliver else 0.0
                # the one UAV is the one resource (docs/MODEL.md#idle-regret)
                regret_t = regret(np.arange(d) == dev, w, 1 if r.idle_regret else None)
                p_unit = power_in_reward_unit(p / d, r.power_unit, world.power_ref_w)
                reward[:, ci, wi, ai] = -(a_next.mean(axis=1) + r.zeta1 * p_unit) - regret_w * regret_t
                next_ac[:, ci, wi, ai] = (a_next - 1) @ radix * n_cell + nci
    p_w = _joint_w(world)
    V = np.zeros((n_a, n_cell, n_w))
    sweeps, delta = 0, np.inf
    while sweeps < max_sweeps and delta >= tol * (1 - gamma) / max(gamma, 1e-12):
        EV = (V @ p_w).reshape(-1)  # E_W'[V(A', cell', W')] for every (A', cell')
        V_new = (reward + gamma * EV[next_ac]).max(axis=-1)
        delta = np.abs(V_new - V).max()
        V = V_new
        sweeps += 1
    EV = (V @ p_w).reshape(-1)
    best = (reward + gamma * EV[next_ac]).argmax(axis=-1)
    return MdpSolution(V, best, actions, p_w, amax, d, n, gamma, sweeps)


class OptimalPolicy(Policy):
    """The value-iteration policy as a simulator policy (privileged: it reads W(t))."""

    name = "mdp-optimal"
    privileged = True

    def __init__(self, solution: MdpSolution):
        super().__init__()
        self.sol = solution

    def _predict(self, obs: Observation, deterministic: bool) -> np.ndarray:
        s = self.sol
        cell = obs.uav_cell[0]
        dev, mv = s.action_list[
            s.actions[s.a_index(obs.aoi), int(cell[0]) * s.cells + int(cell[1]), s.w_index(obs.active)]
        ]
        return np.array([[dev, mv]], dtype=np.int64)


def discounted_return(rewards: np.ndarray, gamma: float) -> float:
    """sum_t gamma^t r(t)."""
    return float(np.sum(rewards * gamma ** np.arange(len(rewards))))


def horizon_for(gamma: float, tail: float = 1e-4) -> int:
    """Slots after which gamma^T < tail."""
    return int(math.ceil(math.log(tail) / math.log(gamma)))
