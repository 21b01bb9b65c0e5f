"""The world: what a scenario and a seed fix before any process runs.

Device positions, the p_dk matrix, the per-slot energy tables and the power
tables are computed once here (scenario -> world), so the per-slot processes
only look numbers up.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from desim_uav.errors import DesimError
from desim_uav.model.channel import db_to_linear, dbm_to_watts, device_tx_power_w, snr_factor
from desim_uav.model.energy import SlotCosts, slot_costs
from desim_uav.model.grid import cell_to_xy, depot_cells, slot_duration_s, xy_to_cell
from desim_uav.model.traffic import stationary_activity
from desim_uav.scenario import Scenario
from desim_uav.streams import stream


@dataclass(frozen=True)
class World:
    """Everything static about one (scenario, seed).

    Attributes
    ----------
    device_xy : (D, 2) metres relative to the BS.
    device_cell : (D, 2) nearest grid indices.
    activation : (D, K) p_dk.
    eps_on, eps_off : (K,) epsilon_k^1, epsilon_k^0.
    start_cells : (U, 2) take-off grid indices.
    depots : (4, 2) corner depot grid indices.
    power_uav : (D, cells, cells) P_d in W when served by a UAV at that grid point.
    power_bs : (D,) P_d in W of the direct-to-BS fallback (BS distance, h_BS).
    stationary_activity : (D,) long-run P(w_d = 1).
    power_ref_w : P_d of a device right below its UAV (L_du = 0), the unit of
        ``reward.power_unit = "normalized"``.
    """

    scenario: Scenario
    seed: int
    layout_seed: int
    device_xy: np.ndarray
    device_cell: np.ndarray
    activation: np.ndarray
    eps_on: np.ndarray
    eps_off: np.ndarray
    start_cells: np.ndarray
    depots: np.ndarray
    costs: SlotCosts
    power_uav: np.ndarray
    power_bs: np.ndarray
    stationary_activity: np.ndarray
    tau_s: float
    power_ref_w: float

    @property
    def n_devices(self) -> int:
        return self.device_xy.shape[0]

    @property
    def n_uavs(self) -> int:
        return self.start_cells.shape[0]

    @property
    def n_events(self) -> int:
        return self.activation.shape[1]

    @property
    def cells(self) -> int:
        return self.scenario.grid.cells

    @cached_property
    def tables(self) -> dict[str, list]:
        """The per-slot lookup tables as nested Python lists (built once per world).

        ``serve_fly``, ``serve_hover`` [x][y] quanta; ``power_uav`` [d][x][y] and
        ``power_bs`` [d] in W; ``valid_moves`` [x][y][move] bool.
        """
        from desim_uav.model.grid import valid_move_mask

        n = self.cells
        valid = [[valid_move_mask((x, y), n).tolist() for y in range(n)] for x in range(n)]
        return {
            "serve_fly": self.costs.serve_fly.tolist(),
            "serve_hover": self.costs.serve_hover.tolist(),
            "power_uav": self.power_uav.tolist(),
            "power_bs": self.power_bs.tolist(),
            "valid_moves": valid,
        }


def _device_positions(sc: Scenario, seed: int) -> np.ndarray:
    g = sc.grid
    if not isinstance(sc.devices.positions, str):
        return np.array(sc.devices.positions, dtype=float).reshape(-1, 2)
    rng = stream(seed, "positions")
    n_points = g.cells * g.cells
    # distinct grid points while there are enough of them, otherwise with replacement
    idx = rng.choice(n_points, size=sc.devices.count, replace=sc.devices.count > n_points)
    cells = np.stack([idx // g.cells, idx % g.cells], axis=1)
    return cell_to_xy(cells, g.cells, g.spacing_m)


def _activation(sc: Scenario, seed: int) -> np.ndarray:
    act = sc.events.activation
    d, k = sc.devices.count, sc.events.count
    if not isinstance(act, str):
        return np.array(act, dtype=float).reshape(d, k)
    rng = stream(seed, "activation")
    if act == "uniform":
        return rng.random((d, k))
    low, high = sc.events.link_strength
    if act == "sparse":
        # each event reaches each device with probability 1/2, with p ~ U(low, high);
        # a device no event reaches gets one at random, so every device can be active
        links = rng.random((d, k)) < 0.5
        strength = rng.uniform(low, high, size=(d, k))
        lonely = ~links.any(axis=1)
        links[np.flatnonzero(lonely), rng.integers(0, k, size=int(lonely.sum()))] = True
        return np.where(links, strength, 0.0)
    # "one_per_device": device d listens only to event d mod K
    p = np.zeros((d, k))
    p[np.arange(d), np.arange(d) % k] = rng.uniform(low, high, size=d)
    return p


def build_world(scenario: Scenario, seed: int | None = None) -> World:
    """The :class:`World` of a :class:`Scenario` (names and files: :func:`load_scenario` first).

    ``seed`` is the run seed (default ``scenario.seed``): it drives the event
    chains, the activity and the policy. The layout (generated positions and
    p_dk) comes from ``scenario.seed`` when ``sim.fixed_world`` is true, so
    replications share one network, and from the run seed otherwise.
    """
    if not isinstance(scenario, Scenario):
        raise DesimError(f"build_world takes a Scenario, not {type(scenario).__name__} {scenario!r:.60}; "
                         "load names and files with desim_uav.scenario.load_scenario")
    sc = scenario
    seed = sc.seed if seed is None else int(seed)
    layout_seed = sc.seed if sc.sim.fixed_world else seed
    g, u, ch = sc.grid, sc.uav, sc.channel
    device_xy = _device_positions(sc, layout_seed)
    device_cell = xy_to_cell(device_xy, g.cells, g.spacing_m)
    activation = _activation(sc, layout_seed)
    depots = depot_cells(g.cells)
    if isinstance(u.start, str):
        start = depots[np.arange(u.count) % 4]
    else:
        start = xy_to_cell(np.array(u.start, dtype=float), g.cells, g.spacing_m)

    g0 = db_to_linear(ch.g0_db)
    noise = dbm_to_watts(ch.noise_dbm)
    snr = snr_factor(ch.packet_bits, ch.bandwidth_hz)
    ii, jj = np.meshgrid(np.arange(g.cells), np.arange(g.cells), indexing="ij")
    grid_xy = cell_to_xy(np.stack([ii, jj], axis=-1), g.cells, g.spacing_m)  # (n, n, 2)
    diff = grid_xy[None, :, :, :] - device_xy[:, None, None, :]
    dist2 = np.sum(diff * diff, axis=-1)  # (D, n, n)
    power_uav = device_tx_power_w(dist2, u.height_m, noise, g0, snr)
    power_bs = device_tx_power_w(np.sum(device_xy**2, axis=1), sc.bs.height_m, noise, g0, snr)
    eps_on = np.array(sc.events.eps_on, dtype=float)
    eps_off = np.array(sc.events.eps_off, dtype=float)
    for arr in (device_xy, device_cell, activation, start, depots, power_uav, power_bs, eps_on, eps_off):
        arr.setflags(write=False)
    return World(
        scenario=sc,
        seed=seed,
        layout_seed=layout_seed,
        device_xy=device_xy,
        device_cell=device_cell,
        activation=activation,
        eps_on=eps_on,
        eps_off=eps_off,
        start_cells=start,
        depots=depots,
        costs=slot_costs(sc),
        power_uav=power_uav,
        power_bs=power_bs,
        stationary_activity=stationary_activity(eps_on, eps_off, activation),
        tau_s=slot_duration_s(g.spacing_m, u.speed_mps),
        power_ref_w=float(device_tx_power_w(0.0, u.height_m, noise, g0, snr)),
    )
