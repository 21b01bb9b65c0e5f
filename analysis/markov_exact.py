"""Exact mean AoI of TDMA and random walk (RW) under Markov traffic, from a Markov chain per device.

Under both policies the schedule ignores the traffic, so device d's AoI
process depends only on the events S(t), its own activity w_d(t) and its own
schedule. The D-device system never has to be built jointly: device d's age
is a Markov chain over

    x(t) = (S(t) in {0,1}^K, phase phi(t) in 0..n-1, A_d(t) in 1..A_max),

the state *after* slot t. One slot, in the simulator's order (docs/MODEL.md,
"Slot semantics"):

    S(t+1) ~ P_S[S(t), .]                      (eq. (State_Matrix), K independent chains)
    phi(t+1) = phi(t) + 1 mod n
    reset with prob. r = c[phi(t+1)] * q_d(S(t+1)),  q_d(S) = 1 - prod_k (1 - p_dk)^{S_k}
    A_d(t+1) = 1 if reset else min(A_d(t) + 1, A_max)        (eq. (AoI_update), reset on delivery)

with phi(t) = t mod n, and c[phi] the probability that device d is
scheduled in such a slot: TDMA serves it once per round of n = n_u slots, at
its position j in its UAV's tour (c = e_j; the stationary law does not
depend on j), RW in every slot with probability min(U, D)/D (n = 1). With
``aoi.reset = "schedule"`` the reset needs no activity, r = c[phi(t+1)].

The stationary law pi of this (2^K n A_max)-state chain comes from one sparse
linear solve (scipy), and

    E[A_d] = sum_x pi(x) A(x),   P(A_d = A_max) = sum_{x: A = A_max} pi(x),
    delivery rate = mean(c) * qbar_d,  qbar_d = stationary P(w_d = 1),

the last one because the schedule is independent of the traffic. The
network's ergodic age A_e (Sec. VI-B) is the average of E[A_d] over devices.

Assumptions (each also met by the simulator, see docs/MODEL.md):

* TDMA as in ``policies/tdma.py``: devices split into U sectors, UAV u
  serving its n_u devices round robin in tour order, one per slot; RW as in
  ``policies/random_walk.py``: each slot a uniformly drawn set of min(U, D)
  distinct devices, independent of everything else.
* Recharging trips change nothing: while a UAV is away its scheduled device
  sends straight to the BS (docs/MODEL.md#direct-to-bs), and neither policy's
  schedule depends on the UAV's position or battery. So this is exact with
  recharging, not just for batteries that never trigger a recall.
* The event chains start stationary (the simulator's choice), A_d = 1 before
  slot 0. The age then depends only on the last A_max - 1 slots, so from slot
  A_max - 1 on the simulator's A_d(t) has exactly its stationary law (TDMA:
  averaged over a whole number of rounds); a warm-up of A_max slots removes
  all initial bias.
* Conflicts never arise: TDMA's shares are disjoint and RW draws distinct
  devices, so no schedule is lost to ``conflicts.duplicate_device``.

:func:`aoi_tail` computes the same law by a second route, P(A_d > a) =
P(no reset in the last a slots), with no linear solve; the tests hold the
two to each other.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from desim_uav.errors import DesimError
from desim_uav.prediction.joint import JointChain
from desim_uav.scenario import Scenario
from desim_uav.world import build_world
from policies.tdma import split_by_angle, tour

#: the exact chains cover these policies (registry names)
EXACT_POLICIES = ("tdma", "random")


@dataclass(frozen=True)
class DeviceAoi:
    """The stationary AoI of one device: E[A_d], P(A_d = A_max), the law of A_d, delivery rate."""

    mean: float
    p_cap: float
    distribution: np.ndarray  # (A_max,) P(A_d = a), a = 1..A_max
    delivery_rate: float


@dataclass(frozen=True)
class ExactAoi:
    """Per-device stationary results of one policy on one world, and the network mean.

    ``per_device`` (D,) E[A_d]; ``p_cap`` (D,) P(A_d = A_max); ``delivery_rate``
    (D,) deliveries per slot; ``activity`` (D,) stationary P(w_d = 1).
    """

    policy: str
    per_device: np.ndarray
    p_cap: np.ndarray
    delivery_rate: np.ndarray
    activity: np.ndarray
    #: per device, c[phi]: P(scheduled in a slot t with t mod n_d = phi)
    service: tuple[np.ndarray, ...]
    #: (2^K, D) reset probability given S when scheduled
    reset_q: np.ndarray
    a_max: int

    @property
    def mean(self) -> float:
        """The ergodic age A_e = (1/D) sum_d E[A_d]."""
        return float(self.per_device.mean())

    def given_events(self, S, start: int) -> dict[str, np.ndarray]:
        """The model's network AoI given a recorded event path, for slots t >= ``start``.

        ``S`` (T, K) 0/1 is S(0..T-1) (a record's ``S``, from slot 0). With
        keep_d(t) = 1 - c_d[t mod n_d] q_d(S(t)) the probability that device
        d is not reset in slot t,

            E[A_d(t) | S]          = sum_{a=0}^{A_max-1} prod_{i<a} keep_d(t - i),
            P(A_d(t) = A_max | S)  = prod_{i<A_max-1} keep_d(t - i),

        averaged over d: ``age`` and ``cap``, (T - start,) each, and per device
        ``device_age``, (T - start, D). Exact for
        t >= A_max - 1, hence ``start >= A_max - 1``. A function of the events
        alone whose time average over whole rounds has expectation ``mean``
        (resp. ``p_cap.mean()``) under stationary events: a control variate
        for simulation (``analysis.confidence.control_variate_interval``).
        """
        S = np.asarray(S, dtype=np.int64)
        T, a_max = S.shape[0], self.a_max
        if not a_max - 1 <= start < T:
            raise ValueError(f"start must be in [A_max - 1, T) = [{a_max - 1}, {T}), got {start}")
        s_idx = S @ (1 << np.arange(S.shape[1]))
        t = np.arange(T)
        c = np.stack([svc[t % svc.size] for svc in self.service], axis=1)  # (T, D)
        keep = 1.0 - c * self.reset_q[s_idx]
        prod = np.ones((T - start, keep.shape[1]))
        age = prod.copy()
        for a in range(1, a_max):
            prod *= keep[start - a + 1 : T - a + 1]
            age += prod
        return {"age": age.mean(axis=1), "cap": prod.mean(axis=1), "device_age": age}

    @property
    def delivery_ratio(self) -> float:
        """Deliveries per active device-slot, sum_d rate_d / sum_d qbar_d (``summarize``'s delivery_ratio)."""
        total = float(self.activity.sum())
        return float(self.delivery_rate.sum() / total) if total > 0 else 0.0


def device_chain(P_S: np.ndarray, q: np.ndarray, service: np.ndarray, a_max: int) -> sp.csr_matrix:
    """The sparse transition matrix over (S, phi, A) of the module docstring.

    ``P_S`` (2^K, 2^K) joint event transitions, ``q`` (2^K,) the reset
    probability given S when scheduled (q_d(S), or ones for reset on
    scheduling), ``service`` (n,) c[phi]. State index ((s * n) + phi) * A_max + (a - 1).
    """
    P_S = np.asarray(P_S, dtype=float)
    q = np.asarray(q, dtype=float)
    c = np.asarray(service, dtype=float)
    n_s, n = P_S.shape[0], c.size
    shape = (n_s, n, a_max, n_s)  # (s, phi, a, s')
    s, phi, a, s2 = np.indices(shape)
    phi2 = (phi + 1) % n
    base = P_S[s, s2]
    r = c[phi2] * q[s2]
    src = ((s * n + phi) * a_max + a).ravel()
    dst_reset = ((s2 * n + phi2) * a_max).ravel()
    dst_age = ((s2 * n + phi2) * a_max + np.minimum(a + 1, a_max - 1)).ravel()
    rows = np.concatenate([src, src])
    cols = np.concatenate([dst_reset, dst_age])
    vals = np.concatenate([(base * r).ravel(), (base * (1 - r)).ravel()])
    keep = vals > 0
    size = n_s * n * a_max
    return sp.csr_matrix((vals[keep], (rows[keep], cols[keep])), shape=(size, size))


def stationary(P: sp.spmatrix, tol: float = 1e-9) -> np.ndarray:
    """pi with pi P = pi, sum pi = 1: (P^T - I) pi = 0 with its first equation replaced by sum pi = 1.

    Needs a single recurrent class (transient states get pi = 0). Raises
    ArithmeticError when the residual ||pi P - pi||_1 exceeds ``tol``.
    """
    size = P.shape[0]
    M = (P.T - sp.identity(size, format="csr")).tolil()
    M[0, :] = np.ones(size)
    b = np.zeros(size)
    b[0] = 1.0
    pi = spsolve(M.tocsc(), b)
    pi = np.clip(pi, 0.0, None)
    pi /= pi.sum()
    resid = float(np.abs(P.T @ pi - pi).sum())
    if not np.isfinite(resid) or resid > tol:
        raise ArithmeticError(f"stationary solve did not converge: residual {resid:.3g}")
    return pi


def device_aoi(P_S: np.ndarray, pi_S: np.ndarray, q: np.ndarray, service, a_max: int, delivery_q=None) -> DeviceAoi:
    """Stationary AoI of one device from its (S, phi, A) chain (module docstring).

    ``q`` (2^K,) is the reset probability given S when scheduled;
    ``delivery_q`` (2^K,) the activity probability q_d(S) used for the
    delivery rate (default ``q``); ``pi_S`` (2^K,) the stationary law of S.
    """
    c = np.asarray(service, dtype=float)
    pi = stationary(device_chain(P_S, q, c, a_max))
    dist = pi.reshape(-1, a_max).sum(axis=0)
    ages = np.arange(1, a_max + 1)
    dq = np.asarray(q if delivery_q is None else delivery_q, dtype=float)
    rate = float(c.mean() * (np.asarray(pi_S) @ dq))
    return DeviceAoi(float(dist @ ages), float(dist[-1]), dist, rate)


def aoi_tail(P_S: np.ndarray, pi_S: np.ndarray, q: np.ndarray, service, a_max: int) -> np.ndarray:
    """(A_max,) P(A_d >= a) for a = 1..A_max, by survival: no solve, a second route to the same law.

    A_d(t) = min(1 + X, A_max), X the slots since the last reset, so
    P(A_d >= a + 1) = P(no reset in slots t-a+1..t). Starting from the
    stationary (S, phi) law pi_S x uniform (the phase of a uniformly chosen
    slot), each slot forward multiplies by P_S, shifts the phase and keeps the
    mass with no reset, y'(s', phi') = sum_s y(s, phi' - 1) P_S[s, s'] (1 - c[phi'] q(s')).
    Then E[A_d] = sum_a P(A_d >= a).
    """
    c = np.asarray(service, dtype=float)
    q = np.asarray(q, dtype=float)
    keep = 1.0 - q[:, None] * c[None, :]  # (2^K, n)
    y = np.outer(pi_S, np.full(c.size, 1.0 / c.size))
    tail = np.empty(a_max)
    tail[0] = 1.0
    for a in range(1, a_max):
        y = np.roll(P_S.T @ y, 1, axis=1) * keep
        tail[a] = y.sum()
    return tail


def _model(world, reset: str):
    chain = JointChain.from_params(world.eps_on, world.eps_off, world.activation)
    q = chain.q  # (2^K, D)
    reset_q = np.ones_like(q) if reset == "schedule" else q
    return chain.dense_transition(), chain.init, q, reset_q


def tdma_service(world) -> list[np.ndarray]:
    """Per device, its TDMA schedule over one round: c = e_j of length n_u.

    As ``policies.tdma.Tdma``: UAV u owns the sector ``split_by_angle`` gives
    it and schedules the device at position j of its tour (``tour``) in the
    slots t with t mod n_u = j.
    """
    cells = np.asarray(world.device_cell)
    service: list[np.ndarray] = [np.zeros(0)] * world.n_devices
    for share in split_by_angle(world.device_xy, world.n_uavs):
        for j, dev in enumerate(tour(cells, share)):
            service[dev] = np.eye(len(share))[j]
    return service


def tdma_periods(world) -> np.ndarray:
    """(D,) round length n_u of each device under TDMA."""
    return np.array([c.size for c in tdma_service(world)], dtype=np.int64)


def exact_aoi(scenario: Scenario, policy: str, seed: int | None = None) -> ExactAoi:
    """Exact stationary AoI of ``policy`` ("tdma" or "random") on the world of ``scenario``.

    The world (positions, p_dk) is ``build_world(scenario, seed)``'s. See the
    module docstring for the chain and its assumptions. One chain of
    2^K x n x A_max states per device (RW: n = 1), e.g. 8 x 5 x 50 for ``paper``.
    """
    if policy not in EXACT_POLICIES:
        raise DesimError(f"exact evaluation covers policies {', '.join(EXACT_POLICIES)}; got {policy!r}")
    world = build_world(scenario, seed)
    sc = world.scenario
    if sc.events.holding != "geometric":
        raise DesimError(
            f'exact evaluation assumes Markov events (events.holding = "geometric"), got {sc.events.holding!r}; simulate it'
        )
    a_max, d, u = sc.aoi.a_max, world.n_devices, world.n_uavs
    P_S, pi_S, q, reset_q = _model(world, sc.aoi.reset)
    if policy == "tdma":
        services = tdma_service(world)
    else:
        services = [np.array([min(u, d) / d])] * d
    res = [device_aoi(P_S, pi_S, reset_q[:, j], services[j], a_max, q[:, j]) for j in range(d)]
    return ExactAoi(
        policy,
        np.array([r.mean for r in res]),
        np.array([r.p_cap for r in res]),
        np.array([r.delivery_rate for r in res]),
        pi_S @ q,
        tuple(services),
        reset_q,
        a_max,
    )


def serve_all_bound(scenario: Scenario, seed: int | None = None) -> ExactAoi:
    """Exact stationary AoI when every active device delivers in every slot: a bound for any policy.

    AoI resets only on a delivery, and a delivery needs the device active
    (eq. (AoI_update)), so along any traffic path A_d(t) >= min(A_max, slots
    since device d was last active) whatever the schedule, the number of UAVs
    or the predictor. The right side is the AoI of serving every active device
    every slot, i.e. the random-walk chain with U = D (service probability 1),
    so ``serve_all_bound(sc).mean`` is a lower bound on the ergodic age of every
    policy on ``sc``'s traffic (tighter than (D/U + 1)/2 when devices are often
    silent). Assumes AoI reset on delivery (``aoi.reset = "delivery"``).
    """
    sc = build_world(scenario, seed).scenario
    if sc.aoi.reset != "delivery":
        raise DesimError('serve_all_bound needs aoi.reset = "delivery" (with reset on scheduling no traffic bound holds)')
    return exact_aoi(sc.override({"uav.count": sc.devices.count}), "random", seed)
