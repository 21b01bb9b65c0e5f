"""The estimate / target network: an MLP Q(s, . | theta) with ReLU (Table I), and the factory of both networks."""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from desim_uav.envs.features import StateLayout
from policies.dqn.device_network import DeviceQNetwork
from policies.dqn.layers import linear_views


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

    def numpy_forward(self):
        """x -> Q(x, .) for one float32 state in numpy, on views of the current parameters
        (:func:`~policies.dqn.layers.linear_views`): the forward pass without torch's per-call dispatch."""
        *hidden, (w_out, b_out) = linear_views(self.net)
        dot, relu = np.dot, np.maximum  # np.dot: the same BLAS call as `@` without the ufunc dispatch

        def forward(x: np.ndarray) -> np.ndarray:
            for w, b in hidden:
                x = relu(dot(x, w) + b, 0.0)
            return dot(x, w_out) + b_out

        return forward


def build_q_network(network: str, n_inputs: int, n_actions: int, hidden=(64, 128, 128, 64), width: int = 64,
                    device_cells=None, move_features: bool = False, grid_cells: int = 11,
                    decomposed: bool = False) -> nn.Module:
    """The estimate/target network of ``DqnConfig.network``: Table I's MLP, or the per-device
    network of :mod:`policies.dqn.device_network` (its D and U follow from the state and action sizes)."""
    if network == "mlp":
        return QNetwork(n_inputs, n_actions, tuple(hidden))
    layout = StateLayout.from_sizes(n_inputs, n_actions)
    return DeviceQNetwork(layout.n_devices, layout.n_uavs, width, device_cells, move_features, grid_cells,
                          decomposed)
