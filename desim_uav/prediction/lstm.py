"""LSTM traffic predictor (Sec. IV-B), in PyTorch. The only module of the package that imports torch.

One model serves all devices: at step t its input is W(t-1) (zeros at t = 0)
and its output D logits for W(t), so the prediction for slot t depends on
W(0..t-1) only, like the filters'. The stacked LSTM layers are the paper's
(64, 128, 64), followed by a linear layer to D outputs; the loss is binary
cross-entropy and the optimiser Adam (Table I).

Training (:meth:`LstmModel.fit`) holds out the last ``val_fraction`` of the
rows, scored as one warmed-up sequence, and stops when that validation loss
has not improved for ``patience`` epochs (``max_epochs`` is only a safety
bound), keeping the best weights. An epoch is ``rows // seq_len`` windows at
random offsets, ``batch_size`` per Adam step; each window's first ``warmup``
slots run the state up from zero and are not scored. What each part buys was
measured on 10 000-slot traces trained on their first 5 000 slots, 3 seeds
(``benchmarks/traffic_regimes.py``; the LSTM's held-out accuracy gap to the
exact filter's, mean / worst seed, on ``noisy_fast``: 0.22 / 0.23 pp with all):

- the output bias starts at the logits of the training rows' activity rates:
  without it rare traffic (``bursty``) sits for ~45 epochs on the plateau of
  the constant predictor, which early stopping takes for convergence (~1.2 pp);
- half the windows come from the time-reversed rows (the traffic law is
  time-reversible: stationary two-state chains or alternating renewal
  periods, independent per-slot draws): without, 0.57 / 0.88 pp (overfitting);
- the validated and kept weights are a moving average of the iterates
  (:func:`_ema_fn`): without, 0.51 / 0.93 pp;
- a 10 % rather than 20 % validation split (0.30 / 0.40 pp; ``paper-slow``
  0.31 / 0.79 instead of 0.05 / 0.06), and the ``warmup`` (0.31 / 0.42 pp
  without);
- gradients are clipped to norm ``clip_norm``, a guard against loss spikes
  (one cost a ``paper-slow`` seed 2 pp with batches of 8);
- a lower learning rate (1e-3) or halving it on plateaus gives the same
  accuracy, the former in 1.6-2x the epochs.

Prediction over a long trace runs in parallel chunks, each
preceded by ``burn_in`` slots that warm the state up (the LSTM forgets far
faster than that), instead of one 200 000-step sequential pass.

Seeded and deterministic on CPU: the seed fixes the initial weights and the
window draws; one torch thread.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn

from desim_uav import checks
from desim_uav.errors import DesimError
from desim_uav.scenario.validate import lstm_table_error

_WINDOW = "slots, allocated up front per window"


@dataclass
class LstmConfig:
    """Hyper-parameters (Table I: layers (64, 128, 64), BCE, Adam; the rest measured, see the module docstring).
    Each field's rule (:mod:`desim_uav.checks`) is checked on construction; every problem is reported at once."""

    hidden: tuple[int, ...] = field(default=(64, 128, 64), metadata=checks.sizes(1, 4096, 16))
    """LSTM layer sizes, the paper's (64, 128, 64)."""
    seq_len: int = field(default=64, metadata=checks.whole(1, 1_000_000, _WINDOW))
    """scored slots per training window"""
    warmup: int = field(default=32, metadata=checks.whole(0, 1_000_000, _WINDOW))
    """slots before them in each window that run the state up from zero, not scored"""
    batch_size: int = field(default=4, metadata=checks.whole(1, 65_536, "windows per step"))
    """windows per Adam step"""
    lr: float = field(default=3e-3, metadata=checks.real(0.0, 1.0, "a step size", lo_open=True, hi_open=True))
    """Adam learning rate"""
    clip_norm: float = field(default=1.0, metadata=checks.real(0.0, 1e12, "a gradient norm"))
    """gradient-norm clip per step (0: none)"""
    ema: float = field(default=0.995, metadata=checks.real(0.0, 1.0, "a decay", hi_open=True))
    """cap on the decay of the moving average of the weights that is validated and kept (0: the raw
    weights); the decay ramps up as (1 + n) / (10 + n) after n steps and stays below the cap in
    runs of ~1 000 steps, so the average spans the last ~10 % of the steps"""
    reverse_augment: bool = field(default=True, metadata=checks.flag())
    """also train on the time-reversed rows (the traffic law is time-reversible)"""
    max_epochs: int = field(default=400, metadata=checks.whole(1, 1_000_000, "epochs"))
    """safety bound on epochs; validation stops training long before it"""
    patience: int = field(default=10, metadata=checks.whole(1, 1_000_000, "epochs"))
    """epochs without validation improvement before stopping"""
    min_delta: float = field(default=1e-5, metadata=checks.real(0.0, 1.0, "a change of the BCE"))
    """improvement of the validation BCE that counts"""
    val_fraction: float = field(default=0.1, metadata=checks.real(0.0, 1.0, "a share of the rows",
                                                                  lo_open=True, hi_open=True))
    """share of the training rows (the last ones) held out for early stopping"""
    burn_in: int = field(default=256, metadata=checks.whole(0, 1_000_000, _WINDOW))
    """slots that warm up the state before each prediction chunk (and the validation split)"""
    chunk: int = field(default=2048, metadata=checks.whole(1, 10_000_000, "slots per chunk"))
    """slots predicted per parallel chunk"""
    seed: int = field(default=0, metadata={"rule": checks.SEED})
    threshold: float = field(default=0.5, metadata=checks.probability())
    """probability above which the binary decision is 'active'"""

    def __post_init__(self) -> None:
        errors = checks.walk(self, "lstm").errors
        if errors:
            raise DesimError("; ".join(errors))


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
    """0-based epoch whose weights were kept"""
    seconds: float = 0.0
    train_slots: int = 0
    """rows given to :meth:`LstmModel.fit` (training and validation split)"""
    stopped_early: bool = False
    """True when validation stopped training, False when ``max_epochs`` did"""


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
        """Train on activity ``w`` (T, D) until the validation loss stops improving; returns the curves.

        The last ``val_fraction`` of the rows is the validation split, scored as
        one contiguous sequence warmed up on the ``burn_in`` training rows
        before it (as :meth:`predict` sees a trace). Each epoch draws
        ``len(train rows) // seq_len`` windows at random offsets (half of them
        from the time-reversed rows when ``reverse_augment``); a window's
        first ``warmup`` slots run the state up from zero and are not scored.
        Losses are per-slot BCE; the kept weights are the averaged ones of the
        best validation epoch.
        """
        cfg = self.config
        w = np.asarray(w, dtype=np.float32)
        if w.ndim != 2 or w.shape[1] != self.n_devices:
            raise DesimError(f"LSTM training trace has shape {w.shape}; expected T x {self.n_devices}")
        T = w.shape[0]
        window = cfg.warmup + cfg.seq_len
        n_val = max(1, int(round(T * cfg.val_fraction)))
        n_fit = T - n_val
        if n_fit < window or T < 2 * window:
            raise DesimError(
                f"LSTM training needs at least {2 * window} slots, got {T}; lower --train-slots"
                " or give a longer trace"
            )
        t0 = time.perf_counter()
        torch.set_num_threads(1)
        x_all = _inputs(w)
        fwd = w[:n_fit]
        # stream 0: the training rows; stream 1: the same rows reversed in time
        streams = [fwd, fwd[::-1]] if cfg.reverse_augment else [fwd]
        xs = torch.from_numpy(np.stack([_inputs(s) for s in streams]))
        ys = torch.from_numpy(np.ascontiguousarray(np.stack(streams)))
        v0 = max(0, n_fit - cfg.burn_in)
        xv = torch.from_numpy(x_all[v0:])[None]
        yv = torch.from_numpy(w[n_fit:])[None]
        with torch.no_grad():  # start the output at the marginal rates (else a long plateau on rare traffic)
            m = np.clip(fwd.mean(axis=0), 1e-3, 1 - 1e-3)
            self.net.head.bias.copy_(torch.from_numpy(np.log(m / (1 - m)).astype(np.float32)))
        gen = torch.Generator().manual_seed(cfg.seed)
        opt = torch.optim.Adam(self.net.parameters(), lr=cfg.lr)
        avg = torch.optim.swa_utils.AveragedModel(self.net, avg_fn=_ema_fn(cfg.ema)) if cfg.ema else None
        evaluated = avg.module if avg is not None else self.net
        loss_fn = nn.BCEWithLogitsLoss()
        offsets = torch.arange(window)
        n_windows = max(1, n_fit // cfg.seq_len)
        best, best_state, stale = np.inf, None, 0
        rep = TrainReport(train_slots=int(T))
        for epoch in range(cfg.max_epochs):
            self.net.train()
            starts = torch.randint(0, n_fit - window + 1, (n_windows,), generator=gen)
            which = torch.randint(0, len(streams), (n_windows,), generator=gen)
            total, n = 0.0, 0
            for i in range(0, n_windows, cfg.batch_size):
                rows = starts[i : i + cfg.batch_size, None] + offsets
                src = which[i : i + cfg.batch_size, None]
                logits, _ = self.net(xs[src, rows])
                loss = loss_fn(logits[:, cfg.warmup :], ys[src, rows][:, cfg.warmup :])
                if not torch.isfinite(loss):
                    raise DesimError(f"LSTM training loss became {loss.item()} at epoch {epoch}")
                opt.zero_grad()
                loss.backward()
                if cfg.clip_norm:
                    nn.utils.clip_grad_norm_(self.net.parameters(), cfg.clip_norm)
                opt.step()
                if avg is not None:
                    avg.update_parameters(self.net)
                total += loss.item() * len(rows)
                n += len(rows)
            evaluated.eval()
            with torch.inference_mode():
                vloss = loss_fn(evaluated(xv)[0][:, n_fit - v0 :], yv).item()
            rep.train_loss.append(total / n)
            rep.val_loss.append(vloss)
            if progress:
                progress(epoch + 1, cfg.max_epochs)
            if vloss < best - cfg.min_delta:
                best, stale, rep.best_epoch = vloss, 0, epoch
                best_state = {k: v.clone() for k, v in evaluated.state_dict().items()}
            else:
                stale += 1
                if stale >= cfg.patience:
                    rep.stopped_early = True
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

        torch.nn.LSTM's gate equations (gates here in the order i, f, o, g, :func:`_numpy_cells`):
        c' = sigma(f) c + sigma(i) tanh(g), h' = sigma(o) tanh(c'), with
        sigma(z) = (1 + tanh(z / 2)) / 2 so that one tanh serves all four gates.
        For B = 1 this is ~10x faster than torch's per-call dispatch, and
        equal to it within float32 rounding (tested against :meth:`predict`).
        """
        x = np.asarray(prev_w, dtype=np.float32)
        for i, (w, b) in enumerate(self._cells):
            n = self._h[i].shape[0]
            z = np.dot(np.concatenate((x, self._h[i])), w) + b  # np.dot: `@` without the ufunc dispatch
            z[:3 * n] *= 0.5
            g = np.tanh(z)
            g[:3 * n] += 1.0
            g[:3 * n] *= 0.5
            c = g[n:2 * n] * self._c[i] + g[:n] * g[3 * n:]
            x = g[2 * n:3 * n] * np.tanh(c)
            self._h[i], self._c[i] = x, c
        logits = np.dot(x, self._head[0]) + self._head[1]
        return 1.0 / (1.0 + np.exp(-logits.astype(np.float64)))

    def step(self, w: np.ndarray) -> np.ndarray:
        """Feed W(t), get the prediction for t+1."""
        return self._step(w)


def _ema_fn(decay: float):
    """Moving average of the weights whose decay ramps up, min(decay, (1 + n) / (10 + n)) after n steps,
    so that it follows the fast early progress instead of lagging ~1 / (1 - decay) steps behind."""

    def avg(averaged, current, n):
        d = min(decay, (1.0 + float(n)) / (10.0 + float(n)))
        return averaged + (current - averaged) * (1.0 - d)

    return avg


def _numpy_cells(net: LstmNet) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per LSTM layer ([W_ih W_hh]^T, b_ih + b_hh) as float32 arrays, the gates reordered from torch's
    (i, f, g, o) to (i, f, o, g) so that the three sigmoid gates are one slice."""
    cells = []
    for layer in net.layers:
        w = torch.cat([layer.weight_ih_l0, layer.weight_hh_l0], dim=1).detach().numpy().T
        b = (layer.bias_ih_l0 + layer.bias_hh_l0).detach().numpy()
        n = b.shape[0] // 4
        order = np.r_[0 : 2 * n, 3 * n : 4 * n, 2 * n : 3 * n]
        cells.append((np.ascontiguousarray(w[:, order]), b[order].copy()))
    return cells


_CACHE: dict[tuple, LstmModel] = {}


class LstmPredictor:
    """Online LSTM predictor for simulations.

    At :meth:`reset` it trains (once per distinct traffic model, cached in the
    process) on ``train_slots`` slots of activity drawn from the world's own
    model with the ``predictor`` stream of its layout seed (the scenario's seed
    with a fixed world), so the simulated trace itself is never used for
    training and the model does not depend on which run trained it first. It hands on the predicted activity vector W(t), 1 where
    P(w_d(t) = 1) > 0.5 (the paper's LSTM-DRL state, Sec. V-A.1), or with
    ``observation.lstm_output = "probability"`` the probabilities themselves.
    The model's own recurrence always runs on probabilities.
    """

    name = "lstm"
    needs_truth = False

    def __init__(self, train_slots: int | None = None, config: LstmConfig | None = None):
        #: None: the scenario's ``observation.lstm_train_slots``
        self.train_slots = train_slots
        self.config = config or LstmConfig()
        self.binary = True

    def reset(self, world) -> None:
        n = self.train_slots or world.scenario.observation.lstm_train_slots
        too_big = lstm_table_error(n, world.n_devices)
        if too_big:
            raise DesimError(too_big)
        # the paper's LSTM-DRL state is the predicted activity vector W(t); probabilities are the option
        self.binary = world.scenario.observation.lstm_output == "binary"
        ev = world.scenario.events
        # the training trace is a function of the traffic model alone (its layout seed, the scenario's with a
        # fixed world), never of the run seed: the model a run gets must not depend on which run of the
        # process trained it first
        key = (world.eps_on.tobytes(), world.eps_off.tobytes(), world.activation.tobytes(), ev.holding,
               ev.holding_cv, n, self.config.seed, world.layout_seed)
        model = _CACHE.get(key)
        if model is None:
            from desim_uav.prediction.synthetic import sample_activity

            w, _ = sample_activity(world.eps_on, world.eps_off, world.activation, n, world.layout_seed,
                                   holding=ev.holding, holding_cv=ev.holding_cv)
            # the model seeds torch's global generator: fork it, so that whatever runs in this process after
            # (a DQN's training) sees the same random stream whether this model was trained here or cached
            with torch.random.fork_rng(devices=[]):
                model = LstmModel(world.n_devices, self.config)
                model.fit(w)
            _CACHE[key] = model
        self.model = model
        self._raw = model.start()
        self._p = self._out(self._raw)

    def _out(self, p: np.ndarray) -> np.ndarray:
        return (p > self.config.threshold).astype(float) if self.binary else p

    def prob(self, truth=None) -> np.ndarray:
        return self._p

    def update(self, w, seen) -> None:
        x = np.asarray(w, dtype=np.float32)
        if seen is not None:  # unseen devices enter as the model's own belief (a probability)
            x = np.where(seen, x, self._raw).astype(np.float32)
        self._raw = self.model.step(x)
        self._p = self._out(self._raw)
