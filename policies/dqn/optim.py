"""Adam over one contiguous parameter buffer (the optimiser of the DQN's estimate network).

Kingma & Ba's Adam with torch's formula (``torch.optim.Adam`` without amsgrad or
weight decay):

    m <- b1 m + (1 - b1) g          v <- b2 v + (1 - b2) g^2
    theta <- theta - (lr / (1 - b1^t)) m / (sqrt(v) / sqrt(1 - b2^t) + eps)

The network's parameters are re-pointed at views of one flat tensor, and their
``.grad`` at views of one flat gradient tensor, so a step is seven whole-buffer
operations instead of work per parameter tensor. For the paper's MLP (≈ 45 000
weights in 10 tensors) a step takes ≈ 70 µs against ≈ 108 µs for
``torch.optim.Adam(fused=True)`` and ≈ 350 µs for the plain one, and it needs no
``torch._dynamo`` import at the first step (≈ 1–2 s, which ``fused=True`` pays);
docs/PERFORMANCE.md. Equal to ``torch.optim.Adam`` to float32 rounding (tested).

Autograd accumulates in place into an existing ``.grad``, so the gradients land
in the one buffer, and :meth:`zero_grad` zeroes it instead of dropping it.
"""

from __future__ import annotations

import math

import torch
from torch import nn


class FlatAdam:
    def __init__(self, module: nn.Module, lr: float, betas: tuple[float, float] = (0.9, 0.999), eps: float = 1e-8):
        self.params = list(module.parameters())
        n = sum(p.numel() for p in self.params)
        self.flat = torch.empty(n, dtype=torch.float32)
        self.grad = torch.zeros(n, dtype=torch.float32)
        offset = 0
        for p in self.params:
            k = p.numel()
            self.flat[offset : offset + k].copy_(p.detach().reshape(-1))
            p.data = self.flat[offset : offset + k].view_as(p)
            p.grad = self.grad[offset : offset + k].view_as(p)
            offset += k
        self.lr, self.betas, self.eps = float(lr), (float(betas[0]), float(betas[1])), float(eps)
        self.m = torch.zeros(n, dtype=torch.float32)
        self.v = torch.zeros(n, dtype=torch.float32)
        self.t = 0
        self._denom = torch.empty(n, dtype=torch.float32)

    def zero_grad(self) -> None:
        self.grad.zero_()

    @torch.no_grad()
    def step(self) -> None:
        self.t += 1
        b1, b2 = self.betas
        self.m.mul_(b1).add_(self.grad, alpha=1.0 - b1)
        self.v.mul_(b2).addcmul_(self.grad, self.grad, value=1.0 - b2)
        step_size = self.lr / (1.0 - b1**self.t)
        torch.sqrt(self.v, out=self._denom).div_(math.sqrt(1.0 - b2**self.t)).add_(self.eps)
        self.flat.addcdiv_(self.m, self._denom, value=-step_size)

    def state_dict(self) -> dict:
        return {"kind": "flat_adam", "m": self.m.clone(), "v": self.v.clone(), "t": self.t,
                "lr": self.lr, "betas": list(self.betas), "eps": self.eps}

    def load_state_dict(self, state: dict) -> None:
        """This optimiser's state, or a ``torch.optim.Adam`` state dict of the same parameters
        (checkpoints written before this optimiser existed)."""
        if state.get("kind") == "flat_adam":
            self.m.copy_(state["m"])
            self.v.copy_(state["v"])
            self.t = int(state["t"])
            return
        per_param = state["state"]
        if not per_param:  # a torch Adam that never stepped (a checkpoint before learning_starts)
            self.m.zero_()
            self.v.zero_()
            self.t = 0
            return
        if len(per_param) != len(self.params):
            raise ValueError(f"optimizer state for {len(per_param)} parameters, the network has {len(self.params)}")
        offset = 0
        for i, p in enumerate(self.params):
            k = p.numel()
            self.m[offset : offset + k].copy_(per_param[i]["exp_avg"].reshape(-1))
            self.v[offset : offset + k].copy_(per_param[i]["exp_avg_sq"].reshape(-1))
            offset += k
        self.t = int(float(per_param[0]["step"]))
