"""One gradient step on the TD error (Algorithm 1, lines 14-15), with the MLP's gradient written out.

For a mini-batch (s, a, r, s', discount, mask(s')) and the target network theta_2,

    y   = r + discount max_{a' valid in s'} Q(s', a' | theta_2)
    L   = mean_b (Q(s_b, a_b | theta_1) - y_b)^2      (Table I: MSE)

and Adam takes one step on theta_1. ``discount`` is the transition's own (the replay memory's
column, ``policies/dqn/replay.py``): gamma once per slot, on the step that completes it, and 1 on
the steps between the UAVs of a slot, so gamma means per slot whatever U is.

:func:`td_update` computes dL/dtheta_1 by back-propagating through the ReLU MLP by hand (one matrix product per layer
and direction) instead of through autograd: torch's autograd bookkeeping costs
more than the arithmetic for a 64-row batch through layers of 64-128 units,
and the hand-written pass halves the update time (docs/PERFORMANCE.md). The
gradients equal autograd's to float32 rounding (tested against
:func:`td_loss_autograd`, which is the same loss written the plain way).
The optimiser is the caller's (:class:`policies.dqn.optim.FlatAdam` in training;
any ``torch.optim`` optimiser works), and the gradients are written into the
parameters' existing ``.grad`` tensors.
"""

from __future__ import annotations

import torch
from torch import nn

from policies.dqn.demo import add_margin_gradient, margin_loss
from policies.dqn.layers import masked_argmax, masked_max
from policies.dqn.network import QNetwork

_NEG = torch.finfo(torch.float32).min


def linear_layers(q: QNetwork) -> list[nn.Linear]:
    """The network's linear layers in order (ReLU between them)."""
    return [m for m in q.net if isinstance(m, nn.Linear)]


def _forward(layers: list[nn.Linear], x: torch.Tensor) -> torch.Tensor:
    for lin in layers[:-1]:
        x = torch.addmm(lin.bias, x, lin.weight.t()).clamp_(min=0.0)
    return torch.addmm(layers[-1].bias, x, layers[-1].weight.t())


@torch.no_grad()
def td_targets(target: list[nn.Linear], r, s2, discount, m2):
    """y = r + discount max over the valid a' of Q(s', a' | theta_2)."""
    return r + discount * torch.where(m2, _forward(target, s2), _NEG).amax(dim=1)


@torch.no_grad()
def td_update(
    estimate: list[nn.Linear],
    target: list[nn.Linear],
    optimizer: torch.optim.Optimizer,
    batch: tuple[torch.Tensor, ...],
    demo: tuple[float, float] | None = None,
) -> float:
    """Set the gradients of ``estimate``'s layers to dL/dtheta_1, step ``optimizer``; return L.

    With ``demo = (margin, weight)`` and a seventh batch column of expert actions, L adds
    weight x DQfD's large-margin loss (``policies/dqn/demo.py``)."""
    s, a, r, s2, discount, m2 = batch[:6]
    y = td_targets(target, r, s2, discount, m2)
    # forward pass of theta_1, keeping each layer's input for the backward pass
    inputs = [s]
    x = s
    for lin in estimate[:-1]:
        x = torch.addmm(lin.bias, x, lin.weight.t()).clamp_(min=0.0)
        inputs.append(x)
    out = torch.addmm(estimate[-1].bias, x, estimate[-1].weight.t())
    rows = torch.arange(out.shape[0])
    diff = out[rows, a] - y
    n = diff.shape[0]
    value = float(diff.dot(diff)) / n
    d_q = diff * (2.0 / n)
    # backward pass: only Q(s_b, a_b) enters the loss
    g = torch.zeros_like(out)
    g[rows, a] = d_q
    if demo is not None:
        value += add_margin_gradient(out, batch[6], demo[0], demo[1], g)
    for i in range(len(estimate) - 1, -1, -1):
        lin = estimate[i]
        if lin.weight.grad is None:  # a torch optimiser's first step
            lin.weight.grad, lin.bias.grad = torch.empty_like(lin.weight), torch.empty_like(lin.bias)
        # into the existing .grad tensors: FlatAdam's are views of its one gradient buffer
        torch.mm(g.t(), inputs[i], out=lin.weight.grad)
        torch.sum(g, dim=0, out=lin.bias.grad)
        if i:
            g = (g @ lin.weight).mul_(inputs[i] > 0)
    optimizer.step()
    return value


def td_loss_autograd(q: nn.Module, target: nn.Module, batch: tuple[torch.Tensor, ...],
                     demo: tuple[float, float] | None = None):
    """The same loss through autograd (any network; the reference the hand-written gradient is tested against)."""
    s, a, r, s2, discount, m2 = batch[:6]
    with torch.no_grad():
        y = r + discount * masked_max(target(s2), m2)
    q_s = q(s)
    q_sa = q_s.gather(1, a[:, None]).squeeze(1)
    value = nn.functional.mse_loss(q_sa, y)
    if demo is not None:
        value = value + demo[1] * margin_loss(q_s, batch[6], demo[0])
    return value


def td_loss_decomposed(q: nn.Module, target: nn.Module, batch: tuple[torch.Tensor, ...],
                       demo: tuple[float, float] | None = None):
    """The TD loss of a reward-decomposed network (``DqnConfig.decompose``, policies/dqn/device_network.py).

    Every part c has its own target, y_c = r_c + discount Q_c(s', a* | theta_2), all at one a* =
    argmax over the valid a' of the whole Q(s', a' | theta_2), so the parts sum to the plain target;
    L = mean_b sum_c (Q_c(s_b, a_b | theta_1) - y_bc)^2. The batch's
    last column holds the r_c (already times reward_scale).
    """
    s, a, _, s2, discount, m2 = batch[:6]
    r_parts = batch[-1]
    with torch.no_grad():
        rows2 = target.rows(s2)
        pick = masked_argmax(target.total(rows2), m2)
        y = r_parts + discount[:, None] * target.parts(s2, pick, rows2)
    rows = q.rows(s)
    pred = q.parts(s, a, rows)
    value = ((pred - y) ** 2).sum(1).mean()
    if demo is not None:
        value = value + demo[1] * margin_loss(q.total(rows), batch[6], demo[0])
    return value
