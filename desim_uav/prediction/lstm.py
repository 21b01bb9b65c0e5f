"""LSTM traffic predictor (Sec. IV-B), in PyTorch. The only module of the package that imports torch.

One model serves all devices: at step t its input is W(t-1) (zeros at t = 0)
and its output D logits for W(t), so the prediction for slot t depends on
W(0..t-1) only, like the filters'. The stacked LSTM layers are the paper's
(64, 128, 64), followed by a linear layer to D outputs; the loss is binary
cross-entropy and the optimiser Adam (Table I).

Training cuts the training rows into sequences of ``seq_len`` slots (each from
a zero state), holds out the last ``val_fraction`` of them, and stops early
when the validation loss has not improved for ``patience`` epochs, keeping the
best weights. Prediction over a long trace runs in parallel chunks, each
preceded by ``burn_in`` slots that warm the state up (the LSTM forgets far
faster than that), instead of one 200 000-step sequential pass.

Seeded and deterministic on CPU: the seed fixes the initial weights and the
batch order; one torch thread.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn

from desim_uav.errors import DesimError


@dataclass
class LstmConfig:
    """Hyper-parameters (defaults: Table I layers, BCE, Adam)."""

    hidden: tuple[int, ...] = (64, 128, 64)
    """LSTM layer sizes, the paper's (64, 128, 64)."""
    seq_len: int = 128
    """slots per training sequence"""
    batch_size: int = 16
    """sequences per Adam step"""
    lr: float = 3e-3
    """Adam learning rate"""
    max_epochs: int = 60
    """upper bound on epochs"""
    patience: int = 6
    """epochs without validation improvement before stopping"""
    val_fraction: float = 0.2
    """share of the training sequences held out for early stopping"""
    burn_in: int = 256
    """slots that warm up the state before each prediction chunk"""
    chunk: int = 2048
    """slots predicted per parallel chunk"""
    seed: int = 0
    threshold: float = 0.5
    """probability above which the binary decision is 'active'"""


class LstmNet(nn.Module):
    def __init__(self, n_devices: int, hidden=(64, 128, 64)):
        super().__init__()
        sizes = (n_devices, *hidden)
        self.layers = nn.ModuleList(nn.LSTM(a, b, batch_first=True) for a, b in zip(sizes[:-1], sizes[1:], strict=True))
        self.head = nn.Linear(hidden[-1], n_devices)

    def forward(self, x, state=None):
        """x (B, L, D) -> logits (B, L, D), new state (list of (h, c) per layer)."""
        new_state = []
        for i, layer in enumerate(self.layers):
            x, s = layer(x, None if state is None else state[i])
            new_state.append(s)
        return self.head(x), new_state


@dataclass
class TrainReport:
    train_loss: list[float] = field(default_factory=list)
    val_loss: list[float] = field(default_factory=list)
    best_epoch: int = 0
    seconds: float = 0.0
    train_slots: int = 0


def _inputs(w: np.ndarray) -> np.ndarray:
    """Shift by one slot: the input at t is W(t-1), zeros at t = 0."""
    x = np.zeros_like(w, dtype=np.float32)
    x[1:] = w[:-1]
    return x


class LstmModel:
    """Train on a trace, predict P(w_d(t) = 1 | W(0..t-1)) on any trace, or step online."""

    def __init__(self, n_devices: int, config: LstmConfig | None = None):
        self.config = config or LstmConfig()
        torch.set_num_threads(1)
        torch.manual_seed(self.config.seed)
        self.n_devices = n_devices
        self.net = LstmNet(n_devices, self.config.hidden)
        self.report = TrainReport()

    def fit(self, w: np.ndarray, progress=None) -> TrainReport:
        """Train on activity ``w`` (T, D); returns loss curves (per-slot BCE)."""
        cfg = self.config
        w = np.asarray(w, dtype=np.float32)
        if w.ndim != 2 or w.shape[1] != self.n_devices:
            raise DesimError(f"LSTM training trace has shape {w.shape}; expected T x {self.n_devices}")
        n_seq = w.shape[0] // cfg.seq_len
        if n_seq < 4:
            raise DesimError(
                f"LSTM training needs at least {4 * cfg.seq_len} slots, got {w.shape[0]}; lower --train-slots"
                " or give a longer trace"
            )
        t0 = time.perf_counter()
        x = torch.from_numpy(_inputs(w)[: n_seq * cfg.seq_len].reshape(n_seq, cfg.seq_len, -1))
        y = torch.from_numpy(w[: n_seq * cfg.seq_len].reshape(n_seq, cfg.seq_len, -1))
        n_val = max(1, int(round(n_seq * cfg.val_fraction)))
        xt, yt, xv, yv = x[:-n_val], y[:-n_val], x[-n_val:], y[-n_val:]
        gen = torch.Generator().manual_seed(cfg.seed)
        opt = torch.optim.Adam(self.net.parameters(), lr=cfg.lr)
        loss_fn = nn.BCEWithLogitsLoss()
        best, best_state, stale = np.inf, None, 0
        rep = TrainReport(train_slots=int(w.shape[0]))
        for epoch in range(cfg.max_epochs):
            self.net.train()
            order = torch.randperm(xt.shape[0], generator=gen)
            total, n = 0.0, 0
            for i in range(0, len(order), cfg.batch_size):
                idx = order[i : i + cfg.batch_size]
                logits, _ = self.net(xt[idx])
                loss = loss_fn(logits, yt[idx])
                if not torch.isfinite(loss):
                    raise DesimError(f"LSTM training loss became {loss.item()} at epoch {epoch}")
                opt.zero_grad()
                loss.backward()
                opt.step()
                total += loss.item() * len(idx)
                n += len(idx)
            self.net.eval()
            with torch.inference_mode():
                vloss = loss_fn(self.net(xv)[0], yv).item()
            rep.train_loss.append(total / n)
            rep.val_loss.append(vloss)
            if progress:
                progress(epoch + 1, cfg.max_epochs)
            if vloss < best - 1e-5:
                best, stale, rep.best_epoch = vloss, 0, epoch
                best_state = {k: v.clone() for k, v in self.net.state_dict().items()}
            else:
                stale += 1
                if stale >= cfg.patience:
                    break
        if best_state is not None:
            self.net.load_state_dict(best_state)
        rep.seconds = time.perf_counter() - t0
        self.report = rep
        return rep

    @torch.inference_mode()
    def predict(self, w: np.ndarray) -> np.ndarray:
        """(T, D) probabilities for every slot of ``w``, row t from W(0..t-1)."""
        cfg = self.config
        w = np.asarray(w, dtype=np.float32)
        x = _inputs(w)
        T = x.shape[0]
        self.net.eval()
        out = np.empty((T, self.n_devices), dtype=np.float64)
        starts = list(range(0, T, cfg.chunk))
        b = cfg.burn_in
        # each segment: burn-in slots (zero-padded before t = 0), the chunk, zero padding after T
        padded = np.vstack([np.zeros((b, self.n_devices), np.float32), x,
                            np.zeros((cfg.chunk, self.n_devices), np.float32)])
        seqs = [padded[s : s + b + cfg.chunk] for s in starts]
        batch = torch.from_numpy(np.stack(seqs))
        probs = torch.sigmoid(self.net(batch)[0]).numpy()
        for i, s in enumerate(starts):
            n = min(cfg.chunk, T - s)
            out[s : s + n] = probs[i, b : b + n]
        return out

    # -- online use inside a simulation ------------------------------------------------
    def start(self) -> np.ndarray:
        """Zero state; the prediction for slot 0. Online steps run the weights in numpy (see :meth:`_step`)."""
        self._cells = _numpy_cells(self.net)
        self._head = (self.net.head.weight.detach().numpy().T.copy(), self.net.head.bias.detach().numpy().copy())
        self._h = [np.zeros(w.shape[1] // 4, np.float32) for w, _ in self._cells]
        self._c = [h.copy() for h in self._h]
        return self._step(np.zeros(self.n_devices, np.float32))

    def _step(self, prev_w: np.ndarray) -> np.ndarray:
        """One time step of the stacked LSTM for one sequence, as numpy float32 products.

        torch.nn.LSTM's gate equations (gate order i, f, g, o):
        c' = sigma(f) c + sigma(i) tanh(g), h' = sigma(o) tanh(c'), with
        sigma(z) = (1 + tanh(z / 2)) / 2 so that one tanh serves all four gates.
        For B = 1 this is ~10x faster than torch's per-call dispatch, and
        equal to it within float32 rounding (tested against :meth:`predict`).
        """
        x = np.asarray(prev_w, dtype=np.float32)
        for i, (w, b) in enumerate(self._cells):
            n = self._h[i].shape[0]
            z = np.concatenate((x, self._h[i])) @ w + b
            z[:2 * n] *= 0.5
            z[3 * n:] *= 0.5
            g = np.tanh(z)
            g[:2 * n] += 1.0
            g[:2 * n] *= 0.5
            g[3 * n:] += 1.0
            g[3 * n:] *= 0.5
            c = g[n:2 * n] * self._c[i] + g[:n] * g[2 * n:3 * n]
            x = g[3 * n:] * np.tanh(c)
            self._h[i], self._c[i] = x, c
        logits = x @ self._head[0] + self._head[1]
        return 1.0 / (1.0 + np.exp(-logits.astype(np.float64)))

    def step(self, w: np.ndarray) -> np.ndarray:
        """Feed W(t), get the prediction for t+1."""
        return self._step(w)


def _numpy_cells(net: LstmNet) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per LSTM layer ([W_ih W_hh]^T, b_ih + b_hh) as float32 arrays."""
    cells = []
    for layer in net.layers:
        w = torch.cat([layer.weight_ih_l0, layer.weight_hh_l0], dim=1).detach().numpy().T.copy()
        b = (layer.bias_ih_l0 + layer.bias_hh_l0).detach().numpy().copy()
        cells.append((w, b))
    return cells


_CACHE: dict[tuple, LstmModel] = {}


class LstmPredictor:
    """Online LSTM predictor for simulations.

    At :meth:`reset` it trains (once per distinct traffic model, cached in the
    process) on ``train_slots`` slots of activity drawn from the world's own
    model with the ``predictor`` stream, so the simulated trace itself is never
    used for training.
    """

    name = "lstm"
    needs_truth = False

    def __init__(self, train_slots: int | None = None, config: LstmConfig | None = None, binary: bool = False):
        #: None: the scenario's ``observation.lstm_train_slots``
        self.train_slots = train_slots
        self.config = config or LstmConfig()
        self.binary = binary

    def reset(self, world) -> None:
        n = self.train_slots or world.scenario.observation.lstm_train_slots
        key = (world.eps_on.tobytes(), world.eps_off.tobytes(), world.activation.tobytes(), n, self.config.seed)
        model = _CACHE.get(key)
        if model is None:
            from desim_uav.prediction.synthetic import sample_activity

            w, _ = sample_activity(world.eps_on, world.eps_off, world.activation, n, world.seed)
            model = LstmModel(world.n_devices, self.config)
            model.fit(w)
            _CACHE[key] = model
        self.model = model
        self._p = self._out(model.start())

    def _out(self, p: np.ndarray) -> np.ndarray:
        return (p > self.config.threshold).astype(float) if self.binary else p

    def prob(self, truth=None) -> np.ndarray:
        return self._p

    def update(self, w, seen) -> None:
        x = np.asarray(w, dtype=np.float32)
        if seen is not None:  # unseen devices enter as the model's own belief
            x = np.where(seen, x, self._p).astype(np.float32)
        self._p = self._out(self.model.step(x))
