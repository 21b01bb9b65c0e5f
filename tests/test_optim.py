"""FlatAdam: torch's Adam over one flat buffer."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")

from policies.dqn.network import QNetwork  # noqa: E402
from policies.dqn.optim import FlatAdam  # noqa: E402


def _loss(net, x):
    return (net(x) ** 2).mean() + net(x)[:, 0].sum() * 0.1


def test_flat_adam_takes_torch_adams_steps():
    torch.manual_seed(0)
    a, b = QNetwork(7, 5, (16, 8)), QNetwork(7, 5, (16, 8))
    b.load_state_dict(a.state_dict())
    start = {k: v.clone() for k, v in a.state_dict().items()}
    ours, ref = FlatAdam(a, 1e-2), torch.optim.Adam(b.parameters(), lr=1e-2, foreach=False)
    x = torch.randn(32, 7)
    for _ in range(25):
        ours.zero_grad()
        _loss(a, x).backward()
        ours.step()
        ref.zero_grad()
        _loss(b, x).backward()
        ref.step()
    for (k, p), q in zip(a.state_dict().items(), b.state_dict().values(), strict=True):
        torch.testing.assert_close(p, q, rtol=1e-5, atol=1e-6, msg=k)
        assert float((p - start[k]).abs().max()) > 1e-3, k  # every tensor moved
    # the parameters are views of the flat buffer, and autograd wrote into the flat gradient
    lo, hi = ours.flat.data_ptr(), ours.flat.data_ptr() + 4 * ours.flat.numel()
    assert all(lo <= p.data_ptr() < hi and p.untyped_storage().data_ptr() == lo for p in a.parameters())
    assert float(ours.grad.abs().sum()) > 0


def test_state_round_trip_and_torch_adam_state_are_loaded():
    torch.manual_seed(1)
    a = QNetwork(4, 3, (8,))
    b = QNetwork(4, 3, (8,))
    b.load_state_dict(a.state_dict())
    ours, ref = FlatAdam(a, 1e-3), torch.optim.Adam(b.parameters(), lr=1e-3)
    x = torch.randn(16, 4)
    for opt, net in ((ours, a), (ref, b)):
        for _ in range(3):
            opt.zero_grad()
            _loss(net, x).backward()
            opt.step()
    c = QNetwork(4, 3, (8,))
    again = FlatAdam(c, 1e-3)
    again.load_state_dict(ours.state_dict())
    assert again.t == 3 and torch.equal(again.m, ours.m) and torch.equal(again.v, ours.v)
    never_stepped = FlatAdam(QNetwork(4, 3, (8,)), 1e-3)
    never_stepped.load_state_dict(torch.optim.Adam(QNetwork(4, 3, (8,)).parameters()).state_dict())
    assert never_stepped.t == 0 and float(never_stepped.m.abs().sum()) == 0.0
    from_torch = FlatAdam(QNetwork(4, 3, (8,)), 1e-3)
    from_torch.load_state_dict(ref.state_dict())  # a checkpoint written with torch.optim.Adam
    assert from_torch.t == 3
    torch.testing.assert_close(from_torch.m, ours.m, rtol=1e-4, atol=1e-7)
    with pytest.raises(ValueError, match="parameters"):
        FlatAdam(QNetwork(4, 3, (8, 8)), 1e-3).load_state_dict(ref.state_dict())
