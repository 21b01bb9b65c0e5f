"""Small torch helpers the Q-networks and the TD targets share: masked maxima, numpy views of layers."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch
from torch import nn


def masked_argmax(q: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """argmax_a Q(s, a) over the valid actions only (mask: 1 valid, 0 invalid)."""
    return torch.where(mask.bool(), q, torch.finfo(q.dtype).min).argmax(dim=-1)


def masked_max(q: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    return torch.where(mask.bool(), q, torch.finfo(q.dtype).min).max(dim=-1).values


def numpy_layer(module: nn.Module, dtype=np.float32) -> Callable[[np.ndarray], np.ndarray]:
    """``module`` as a function of a numpy array of rows: on numpy *views* of its parameters (float32), or on
    copies of them in ``dtype`` (float64: a fixed policy, see :meth:`DeviceQNetwork.numpy_forward`).

    ``nn.Linear``, ``nn.ReLU`` and ``nn.Sequential`` of them; any other layer is refused, so a network
    that gains one fails here instead of acting with a forward pass that skips it. The optimiser and
    ``load_state_dict`` update parameters in place, so the views always hold the current weights: the
    function follows training without copying (build it after any re-pointing of the parameters, as
    :class:`~policies.dqn.optim.FlatAdam` does, which keeps them in place from then on). A copy does not follow.
    """
    if isinstance(module, nn.Linear):
        w, b = module.weight.detach().numpy().T, module.bias.detach().numpy()
        if dtype != np.float32:
            w, b = w.astype(dtype), b.astype(dtype)
        dot = np.dot  # the same BLAS call as `@` without the ufunc dispatch
        return lambda x: dot(x, w) + b
    if isinstance(module, nn.ReLU):
        return lambda x: np.maximum(x, 0.0)
    if isinstance(module, nn.Sequential):
        steps = [numpy_layer(m, dtype) for m in module]

        def run(x: np.ndarray) -> np.ndarray:
            for f in steps:
                x = f(x)
            return x

        return run
    raise TypeError(f"no numpy counterpart for {type(module).__name__}; add one to policies/dqn/layers.py")
