"""The estimate / target network: an MLP Q(s, . | theta) with ReLU (Table I), and the factory of both networks.

Every network says what rebuilds it (:meth:`spec`, stored in each checkpoint) and gives its acting path,
:meth:`numpy_forward`, from its own layers (:func:`policies.dqn.layers.numpy_layer`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch import nn

from desim_uav.envs.features import StateLayout
from policies.dqn.device_network import DeviceQNetwork
from policies.dqn.layers import numpy_layer


class QNetwork(nn.Module):
    def __init__(self, n_inputs: int, n_actions: int, hidden=(64, 128, 128, 64)):
        super().__init__()
        self.n_inputs, self.n_actions, self.hidden = int(n_inputs), int(n_actions), tuple(int(h) for h in hidden)
        layers: list[nn.Module] = []
        width = n_inputs
        for h in hidden:
            layers += [nn.Linear(width, h), nn.ReLU()]
            width = h
        layers.append(nn.Linear(width, n_actions))
        self.net = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)

    def spec(self) -> dict[str, Any]:
        return {"kind": "mlp", "n_inputs": self.n_inputs, "n_actions": self.n_actions, "hidden": list(self.hidden)}

    def numpy_forward(self, fixed: bool = False):
        """X -> Q(X, .) for float32 states in numpy, (B, n_in) -> (B, n_actions) or one state (n_in,) ->
        (n_actions,): the forward pass without torch's per-call dispatch, on views of the current parameters,
        or with ``fixed`` on float64 copies (see :meth:`policies.dqn.device_network.DeviceQNetwork.numpy_forward`)."""
        if not fixed:
            return numpy_layer(self.net)
        f = numpy_layer(self.net, np.float64)
        return lambda x: f(x.astype(np.float64))


def build_q_network(network, n_inputs: int, n_actions: int, device_cells=None, grid_cells: int = 11) -> nn.Module:
    """The estimate/target network of a ``DqnConfig.network`` group: Table I's MLP, or the per-device
    network of :mod:`policies.dqn.device_network` (its D and U follow from the state and action sizes)."""
    if network.kind == "mlp":
        return QNetwork(n_inputs, n_actions, tuple(network.hidden))
    layout = StateLayout.from_sizes(n_inputs, n_actions)
    return DeviceQNetwork(layout.n_devices, layout.n_uavs, network.width, device_cells, network.move_features,
                          grid_cells, network.decompose)


def network_from_spec(spec: dict[str, Any]) -> nn.Module:
    """The network a checkpoint's ``spec`` describes (:meth:`QNetwork.spec`, :meth:`DeviceQNetwork.spec`),
    with fresh weights; its state dict (buffers included) comes after."""
    s = dict(spec)
    kind = s.pop("kind")
    if kind == "mlp":
        return QNetwork(s["n_inputs"], s["n_actions"], tuple(s["hidden"]))
    if kind == "device":
        return DeviceQNetwork(s["n_devices"], s["n_uavs"], s["width"], None, s["move_features"], s["grid_cells"],
                              s["decomposed"])
    raise ValueError(f"unknown network kind {kind!r}")

