"""Small torch helpers the Q-networks and the TD targets share: masked maxima, numpy views of layers."""

from __future__ import annotations

import torch
from torch import nn


def masked_argmax(q: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """argmax_a Q(s, a) over the valid actions only (mask: 1 valid, 0 invalid)."""
    return torch.where(mask.bool(), q, torch.finfo(q.dtype).min).argmax(dim=-1)


def masked_max(q: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    return torch.where(mask.bool(), q, torch.finfo(q.dtype).min).max(dim=-1).values


def linear_views(seq: nn.Sequential) -> list[tuple]:
    """(W^T, b) of every linear layer of ``seq``, in order, as numpy *views* of the parameters.

    The optimiser and ``load_state_dict`` update parameters in place, so the
    views always hold the current weights: a numpy forward pass built on them
    follows training without copying.
    """
    return [(m.weight.detach().numpy().T, m.bias.detach().numpy()) for m in seq if isinstance(m, nn.Linear)]
