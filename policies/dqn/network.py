"""The estimate / target network: an MLP Q(s, . | theta) with ReLU (Table I)."""

from __future__ import annotations

import torch
from torch import nn


class QNetwork(nn.Module):
    def __init__(self, n_inputs: int, n_actions: int, hidden=(64, 128, 128, 64)):
        super().__init__()
        layers: list[nn.Module] = []
        width = n_inputs
        for h in hidden:
            layers += [nn.Linear(width, h), nn.ReLU()]
            width = h
        layers.append(nn.Linear(width, n_actions))
        self.net = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


def masked_argmax(q: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """argmax_a Q(s, a) over the valid actions only (mask: 1 valid, 0 invalid)."""
    return torch.where(mask.bool(), q, torch.finfo(q.dtype).min).argmax(dim=-1)


def masked_max(q: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    return torch.where(mask.bool(), q, torch.finfo(q.dtype).min).max(dim=-1).values


def numpy_layers(q: QNetwork) -> list[tuple]:
    """(W^T, b) of every linear layer as numpy *views* of the parameters.

    The optimiser and ``load_state_dict`` update parameters in place, so the
    views always hold the current weights; :func:`forward_numpy` on them is
    the network's forward pass without torch's per-call dispatch.
    """
    return linear_views(q.net)


def linear_views(seq: nn.Sequential) -> list[tuple]:
    """(W^T, b) numpy views of every linear layer of ``seq``, in order (see :func:`numpy_layers`)."""
    return [(m.weight.detach().numpy().T, m.bias.detach().numpy()) for m in seq if isinstance(m, nn.Linear)]


def forward_numpy(layers: list[tuple], x):
    """Q(s, .) for one state from :func:`numpy_layers` (ReLU between layers)."""
    import numpy as np

    *hidden, (w_out, b_out) = layers
    for w, b in hidden:
        x = np.maximum(x @ w + b, 0.0)
    return x @ w_out + b_out


def build_q_network(network: str, n_inputs: int, n_actions: int, hidden=(64, 128, 128, 64), width: int = 64,
                    device_cells=None, move_features: bool = False, grid_cells: int = 11,
                    decomposed: bool = False) -> nn.Module:
    """The estimate/target network of ``DqnConfig.network``: Table I's MLP, or the per-device
    network of :mod:`policies.dqn.device_network` (its D and U follow from the state and action sizes)."""
    if network == "mlp":
        return QNetwork(n_inputs, n_actions, tuple(hidden))
    from policies.dqn.device_network import DeviceQNetwork

    d = n_actions // 5 - 1
    return DeviceQNetwork(d, (n_inputs - 3 * d) // 5, width, device_cells, move_features, grid_cells, decomposed)


def numpy_forward(q: nn.Module):
    """x -> Q(x, .) for one float32 state in numpy, on views of ``q``'s current parameters."""
    if isinstance(q, QNetwork):
        layers = numpy_layers(q)
        return lambda x: forward_numpy(layers, x)
    from policies.dqn.device_network import device_numpy_forward

    return device_numpy_forward(q)
