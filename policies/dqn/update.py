"""The TD loss of one gradient step (Algorithm 1, lines 14-15).

For a mini-batch (s, a, r, s', discount, mask(s')) and the target network theta_2,

    y   = r + discount max_{a' valid in s'} Q(s', a' | theta_2)
    L   = mean_b (Q(s_b, a_b | theta_1) - y_b)^2      (Table I: MSE)

and Adam takes one step on theta_1 (the caller's optimiser; autograd gives the gradient).
``discount`` is the transition's own (the replay memory's column, ``policies/dqn/replay.py``):
gamma once per slot, on the step that completes it, and 1 on the steps between the UAVs of a
slot, so gamma means per slot whatever U is.

``group = U > 1`` is value decomposition (VDN, ``learner = "vdn"``, policies/dqn/team.py): the batch holds
slots of U consecutive rows, one per UAV, all with the slot's team reward and discount; the team's
Q(s, a) = sum_u Q(s_u, a_u), its target r + discount sum_u max_a' Q(s'_u, a' | theta_2) (each UAV's own
greedy action, so the UAVs can act apart), and the loss is over slots.
"""

from __future__ import annotations

import torch
from torch import nn

from policies.dqn.demo import margin_loss
from policies.dqn.layers import masked_argmax, masked_max


def _rows(q: nn.Module, target: nn.Module, s: torch.Tensor, s2: torch.Tensor):
    """The per-device network's rows of s (estimate network, with gradient) and of s' (target network).
    The parameter-free part of both passes (the device features) comes from one call on s and s' when the
    two networks hold the same world (the trainer's: the target is a copy of the estimate network)."""
    first = second = None
    if q.same_inputs(target):
        inputs = q.inputs(torch.cat([s, s2]))
        n = s.shape[0]
        first = tuple(None if x is None else x[:n] for x in inputs)
        second = tuple(None if x is None else x[n:] for x in inputs)
    with torch.no_grad():
        rows2 = target.rows(s2, second)
    return q.rows(s, first), rows2


def _team(x: torch.Tensor, group: int) -> torch.Tensor:
    """Rows (N, ...) -> the sums over each slot's ``group`` consecutive rows (N / group, ...)."""
    return x.reshape(-1, group, *x.shape[1:]).sum(1)


def td_loss(q: nn.Module, target: nn.Module, batch: tuple[torch.Tensor, ...],
            demo: tuple[float, float] | None = None, group: int = 1):
    """L of the module docstring; with ``demo = (margin, weight)`` and a seventh batch column of expert
    actions, plus weight x DQfD's large-margin loss (``policies/dqn/demo.py``); ``group``: the module
    docstring."""
    s, a, r, s2, discount, m2 = batch[:6]
    if hasattr(q, "inputs"):  # the per-device network
        rows, rows2 = _rows(q, target, s, s2)
        q_s, q_s2 = q.values(rows), target.values(rows2)
    else:
        with torch.no_grad():
            q_s2 = target(s2)
        q_s = q(s)
    q_sa = q_s.gather(1, a[:, None]).squeeze(1)
    with torch.no_grad():
        boot = masked_max(q_s2, m2)
        if group > 1:
            boot, r, discount = _team(boot, group), r[::group], discount[::group]
        y = r + discount * boot
    if group > 1:
        q_sa = _team(q_sa, group)
    value = nn.functional.mse_loss(q_sa, y)
    if demo is not None:
        value = value + demo[1] * margin_loss(q_s, batch[6], demo[0])
    return value


def td_loss_decomposed(q: nn.Module, target: nn.Module, batch: tuple[torch.Tensor, ...],
                       demo: tuple[float, float] | None = None, group: int = 1):
    """The TD loss of a reward-decomposed network (``network.decompose``, policies/dqn/device_network.py).

    Every part c has its own target, y_c = r_c + discount Q_c(s', a* | theta_2), all at one a* =
    argmax over the valid a' of the whole Q(s', a' | theta_2), so the parts sum to the plain target;
    L = mean_b sum_c (Q_c(s_b, a_b | theta_1) - y_bc)^2. The batch's
    last column holds the r_c (already times reward_scale). ``group``: the module docstring, part by part.
    """
    s, a, _, s2, discount, m2 = batch[:6]
    r_parts = batch[-1]
    rows, rows2 = _rows(q, target, s, s2)
    with torch.no_grad():
        pick = masked_argmax(target.total(rows2), m2)
        boot = target.parts(s2, pick, rows2)
        if group > 1:
            boot, r_parts, discount = _team(boot, group), r_parts[::group], discount[::group]
        y = r_parts + discount[:, None] * boot
    pred = q.parts(s, a, rows)
    if group > 1:
        pred = _team(pred, group)
    value = ((pred - y) ** 2).sum(1).mean()
    if demo is not None:
        value = value + demo[1] * margin_loss(q.total(rows), batch[6], demo[0])
    return value
