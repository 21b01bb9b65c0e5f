"""A rotary-wing UAV: service slots, the battery, and the recharging trip (Sec. II-A, P1)."""

from __future__ import annotations

from collections.abc import Generator
from functools import lru_cache

from simpy.core import Environment

from desim_uav.model.grid import path_to_nearest_depot
from desim_uav.processes.boundary import BoundaryTimeout

SERVICE, TRANSIT, CHARGING = 0, 1, 2
MODE_NAMES = ("service", "transit", "charging")


class Uav:
    """One UAV. Its process is the recharging cycle; the controller drives its slots.

    In ``SERVICE`` the controller applies the policy's move and schedule each
    slot through :meth:`pay`. Before a slot, :meth:`needs_recall` asks whether
    one more slot of service could leave it unable to reach the nearest depot;
    if so the controller calls :meth:`recall`. The UAV then flies home at v_u,
    one grid step per slot (``TRANSIT``), charges for ``duration`` slots
    (``CHARGING``) and comes back into service, full, from the depot. While it
    is away its scheduled devices send straight to the BS.
    """

    def __init__(
        self,
        env: Environment,
        index: int,
        start_cell: tuple[int, int],
        cells: int,
        full: int,
        fly_cost: int,
        max_service_cost: int,
        charge_slots: int,
    ):
        self.env = env
        self.index = index
        self.cell = (int(start_cell[0]), int(start_cell[1]))
        self.cells = cells
        self.full = full
        self.battery = full
        self.fly_cost = fly_cost
        self.max_service_cost = max_service_cost
        self.charge_slots = charge_slots
        self.mode = SERVICE
        self.trips = 0
        self._path: list[tuple[int, int]] = []
        self._recalled = env.event()
        #: per cell: grid steps to the nearest depot, and the battery below which one more slot of
        #: service could strand the UAV (read-only tables, shared by every UAV of the same geometry)
        self._steps, self.recall_floor = _depot_tables(cells, fly_cost, max_service_cost)
        self.process = env.process(self.recharge_cycle())

    # -- state ---------------------------------------------------------------------
    @property
    def delta(self) -> int:
        """Delta_u: battery minus the quanta needed to reach the nearest depot."""
        x, y = self.cell
        return self.battery - self._steps[x][y] * self.fly_cost

    def needs_recall(self) -> bool:
        """Whether the worst slot of service, ending one step farther out, could strand it.

        That is Delta_u - max_service - fly < 0, read from :attr:`recall_floor`.
        """
        x, y = self.cell
        return self.battery < self.recall_floor[x][y]

    # -- per-slot actions (called by the controller) ----------------------------------
    def pay(self, cost: int) -> None:
        """Take ``cost`` quanta for this slot, eq. (available_energy)."""
        self.battery -= cost

    def recall(self) -> None:
        """Start the recharging trip now: this slot is its first step home, or its first
        slot of charging when it is already at a depot."""
        self._path = path_to_nearest_depot(self.cell, self.cells)
        self.mode = TRANSIT if self._path else CHARGING
        self._recalled.succeed(len(self._path))

    def transit_step(self) -> int:
        """Fly the next grid step home; returns the quanta paid (0 once at the depot)."""
        if not self._path:
            return 0
        self.cell = self._path.pop(0)
        self.battery -= self.fly_cost
        return self.fly_cost

    # -- process ---------------------------------------------------------------------
    def recharge_cycle(self) -> Generator:
        while True:
            steps = yield self._recalled
            yield BoundaryTimeout(self.env, steps)  # flying home, one step per slot
            self.mode = CHARGING
            yield BoundaryTimeout(self.env, self.charge_slots)
            self.battery = self.full
            self.mode = SERVICE
            self.trips += 1
            self._recalled = self.env.event()


@lru_cache(maxsize=32)
def _depot_tables(cells: int, fly_cost: int, max_service_cost: int) -> tuple[tuple[tuple[int, ...], ...], ...]:
    """Per cell: grid steps to the nearest depot, and the recall floor (tuples: shared, so read-only)."""
    m = cells - 1
    steps = tuple(tuple(min(x, m - x) + min(y, m - y) for y in range(cells)) for x in range(cells))
    floor = tuple(tuple(s * fly_cost + max_service_cost + fly_cost for s in row) for row in steps)
    return steps, floor
