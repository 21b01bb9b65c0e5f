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
