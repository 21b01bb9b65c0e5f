"""DQN training, top to bottom (Algorithms 1 and 2 of the paper; CleanRL's layout).

The agent acts on :class:`desim_uav.envs.UavAoIEnv`: the state of Sec. V-A.1
(AoI, UAV positions, Delta_u, the predictor's activity; the predictor decides
FA-DRL, Bayes-DRL, LSTM-DRL or genie-DRL), one UAV's (device, move) per
environment step, and the reward of eq. (reward_function), paid on the step
that completes the slot. Discounting is per slot: a transition between two
UAVs of the same slot has discount 1, the one that completes the slot gamma
(the paper's MDP has one step per slot; docs/MODEL.md#action-space).

:func:`train` reads as Algorithm 1: set up (:class:`Run`), resume or start, then
per step :meth:`Run.act`, :meth:`Run.store`, :meth:`Run.learn`, and at each
episode end :meth:`Run.end_episode` (log row, callbacks, checkpoint). The options
that are not Algorithm 1 (demonstrations, reward shaping, held-out selection,
TensorBoard) are callbacks (``policies/dqn/callbacks.py``): the loop calls their
hooks and knows nothing else about them. Reward decomposition (``decompose``)
asks the environment for r(t)'s parts and changes what the replay memory stores
and the loss (``update.td_loss_decomposed``), not the loop's order. The decentralised
learners (``learner = "independent" | "vdn"``, ``policies/dqn/team.py``) run the same loop
on the parallel env, where one step is a slot: every UAV's decision at once, counted as U
steps, each with its turn at :meth:`Run.learn`.

Checkpoints are taken at episode boundaries, where the environment's whole
state is its random generator (a running SimPy episode holds generator frames,
which cannot be saved): the first boundary after every 1/``checkpoints`` of the
steps, and at the end. Re-running with the same folder resumes from the last
one and gives, on CPU, the same network as an uninterrupted run.
"""

from __future__ import annotations

import csv
import functools
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from desim_uav.atomic import atomic_write_text
from desim_uav.errors import DesimError
from desim_uav.scenario import dump_toml, load_scenario
from policies.dqn import checkpoint, team
from policies.dqn.callbacks import Callback, TensorBoard
from policies.dqn.checkpoint import BEST_FILENAME, EVAL_LOG
from policies.dqn.config import DqnConfig
from policies.dqn.demo import Demonstrations
from policies.dqn.network import build_q_network
from policies.dqn.optim import FlatAdam
from policies.dqn.replay import ReplayBuffer
from policies.dqn.selection import BestSelector
from policies.dqn.shaping import Shaping
from policies.dqn.update import td_loss, td_loss_decomposed

LOG_FIELDS = ("step", "episode", "episode_reward", "mean_aoi", "epsilon", "loss", "steps_per_s")


class TrainingDiverged(DesimError):
    """A loss or reward became NaN or infinite."""


@dataclass
class TrainResult:
    run_dir: Path
    steps: int
    episodes: int
    resumed_from: int
    finished: bool = False  #: the run reached total_timesteps (False: paused or stopped early)


def train(
    scenario: Any,
    predictor: str,
    config: DqnConfig,
    run_dir: str | Path,
    progress: Callable[[int, int], None] | None = None,
    stop_after: int | None = None,
    tensorboard: str | Path | None = None,
    pause: Callable[[], bool] | None = None,
) -> TrainResult:
    """Train (or resume) a DQN into ``run_dir``; see the module docstring.

    ``stop_after`` ends the process-local loop early after that many steps
    without a final checkpoint (for tests of interrupted runs). ``tensorboard``
    names a folder for TensorBoard event files with the log.csv scalars (needs
    the optional ``tensorboard`` package; a resumed run drops the events after
    its checkpoint, as log.csv does). ``pause()`` is asked after each checkpoint but the last: when it
    says so, the call returns there, and the next call with the same folder goes on from it (the sweeps'
    training tasks run in such segments, :mod:`analysis.sweep.training`).
    """
    run_dir = Path(run_dir)
    if run_dir.exists() and not run_dir.is_dir():
        raise DesimError(f"--out {str(run_dir)!r} is a file; give a new folder, or the folder of the run to resume")
    board = TensorBoard(tensorboard, LOG_FIELDS[2:]) if tensorboard else None  # a missing package fails first
    run = Run(load_scenario(scenario), predictor, config, run_dir, board)
    if (run_dir / checkpoint.FILENAME).exists():
        if run.resume():
            return run.result(finished=True)
    else:
        run.start()
    total, ran = config.total_timesteps, 0
    with run.open_log() as log:
        obs, info = run.obs, run.info
        # -- Algorithm 1, lines 10-19: episodes of steps ---------------------------------
        while run.step < total:
            action, expert = run.act(obs, info)  # line 12
            next_obs, done, next_info = run.store(obs, info, action, expert)  # line 13
            for _ in range(min(run.decisions, total - run.step)):  # one UAV's decision; a team's slot: U of them
                run.learn()  # lines 14-15
                run.step += 1
                ran += 1
            obs, info = next_obs, next_info
            if progress is not None and run.step % 256 < run.decisions:
                progress(run.step, total)
            if done:
                if run.end_episode(log) and pause is not None and pause():
                    return run.result()
                obs, info = run.env.reset()
            if stop_after is not None and ran >= stop_after:
                return run.result()
    run.finish()
    if progress is not None:
        progress(run.step, total)
    return run.result(finished=True)


class Run:
    """One training run: the environment, both networks, Adam, the replay memory, the generators, the
    options as callbacks, and the counters a checkpoint holds."""


    # -- Algorithm 1, lines 1-2: devices, the state, epsilon, gamma, alpha, O -----------
    def __init__(self, sc, predictor: str, cfg: DqnConfig, run_dir: Path, board: TensorBoard | None) -> None:
        torch.set_num_threads(1)
        self.sc, self.predictor, self.cfg, self.run_dir, self.board = sc, predictor, cfg, run_dir, board
        u, net = cfg.update, cfg.network
        decompose = net.kind == "device" and net.decompose
        self.team = cfg.learner != "central"  # the decentralised learners: policies/dqn/team.py
        self.env = env = self.make_env(decompose)
        #: UAV decisions per environment step (the central learner: one; a team: U, every UAV at once)
        self.decisions = env.n_uavs if self.team else 1
        view = env.view
        self.n_in, self.n_act = int(env.observation_space.shape[0]), int(env.action_space.n)
        torch.manual_seed(cfg.seed)
        cells = _device_cells(sc, view) if net.kind == "device" else None
        self.q = build_q_network(net, self.n_in, self.n_act, cells, sc.grid.cells)  # estimate network, theta_1
        self.target = build_q_network(net, self.n_in, self.n_act, cells, sc.grid.cells)  # target network, theta_2
        self.target.load_state_dict(self.q.state_dict())
        self.optimizer = FlatAdam(self.q, u.learning_rate)  # Adam (Table I), over one flat buffer: optim.py
        self.q_forward = self.q.numpy_forward()  # the acting path, on views of the (now flat) parameters
        demo_steps = cfg.demo.steps if cfg.demo is not None else 0
        self.n_parts = view.n_devices + 1 if decompose else 0  # r(t)'s terms (reward decomposition)
        self.no_parts = np.zeros(self.n_parts)  # a mid-slot step's terms (read only: memory.add copies it)
        group = self.decisions if cfg.learner == "vdn" else 1  # rows sampled together: a VDN slot's U
        capacity = max(group, min(u.buffer_size, cfg.total_timesteps) // group * group)
        self.memory = ReplayBuffer(capacity, self.n_in, self.n_act, keep=demo_steps, n_parts=self.n_parts, group=group)
        self.rng = np.random.default_rng(cfg.seed)
        loss = td_loss_decomposed if decompose else td_loss  # per part of r(t) when decomposed
        self.loss_fn = loss if group == 1 else functools.partial(loss, group=group)
        self.demo_loss = (cfg.demo.margin, cfg.demo.weight) if demo_steps else None
        self.scenario_toml = dump_toml(sc, with_docs=False)
        self.callbacks: list[Callback] = []  # the options (callbacks.py), each only where it is on
        if demo_steps:  # the first demo_steps steps acted by greedy (demo.py)
            self.callbacks.append(Demonstrations(cfg.demo.policy, view, demo_steps))
        if u.shaping:  # potential-based shaping of the learner's rewards (shaping.py)
            self.callbacks.append(Shaping(u.shaping, view.layout, sc.aoi.a_max))
        if cfg.eval is not None:  # held-out evaluations and best.pt (selection.py)
            ev = cfg.eval
            self.callbacks.append(BestSelector(sc, predictor, ev.every, ev.episodes, ev.slots, run_dir, self.n_in,
                                               simultaneous=self.team))
        if board is not None:
            self.callbacks.append(board)
        x = cfg.exploration
        self.linear_e = x.fraction * cfg.total_timesteps if x.schedule == "linear" else 0.0
        self.every = max(1, cfg.total_timesteps // cfg.checkpoints)
        self.step, self.episode, self.epsilon, self.log_rows, self.resumed_from = 0, 0, x.start, 0, 0
        self.loss, self.episode_reward, self.episode_aoi, self.n_slots = float("nan"), 0.0, 0.0, 0
        self.obs = self.info = None

    def make_env(self, reward_parts: bool):
        """The environment the run steps: the Gymnasium env, one UAV's decision a step; a team's, the parallel
        env, a slot a step (:class:`policies.dqn.team.TeamEnv`)."""
        from desim_uav.envs import UavAoIEnv

        sc, pred, horizon = self.sc, self.predictor, self.cfg.horizon
        if self.team:
            return team.TeamEnv(sc, pred, horizon, reward_parts)
        return UavAoIEnv(scenario=sc, predictor=pred, horizon=horizon, reward_parts=reward_parts)

    # -- a fresh run, or back to the last checkpoint ---------------------------------------
    def start(self) -> None:
        cfg, run_dir = self.cfg, self.run_dir
        run_dir.mkdir(parents=True, exist_ok=True)
        atomic_write_text(run_dir / "scenario.toml", self.scenario_toml)
        atomic_write_text(run_dir / "config.json", json.dumps({"predictor": self.predictor, **cfg.to_dict()}, indent=2) + "\n")
        for stale in (BEST_FILENAME, EVAL_LOG):  # a fresh start: nothing of an abandoned run may act or show
            (run_dir / stale).unlink(missing_ok=True)
        self.obs, self.info = self.env.reset(seed=cfg.seed)
        self._started()

    def resume(self) -> bool:
        """Back to the checkpoint of the folder; True if that run had finished."""
        ck = checkpoint.load(self.run_dir)
        _check_same_run(ck, self.cfg, self.scenario_toml, self.predictor, self.run_dir)
        self.q.load_state_dict(ck["q"])
        self.target.load_state_dict(ck["target"])
        self.optimizer.load_state_dict(ck["optimizer"])
        self.memory.load_state_dict(ck["replay"])
        self.rng.bit_generator.state = ck["rng"]["numpy"]
        torch.set_rng_state(ck["rng"]["torch"])
        self.step, self.episode, self.epsilon, self.log_rows = ck["step"], ck["episode"], ck["epsilon"], ck["log_rows"]
        for cb in self.callbacks:
            if cb.key:
                cb.load_state_dict(ck[cb.key])
        self.resumed_from = self.step
        if ck.get("finished"):
            return True
        self.env.reset(seed=0)  # builds the environment, then its generator is put back
        self.env.np_random.bit_generator.state = ck["rng"]["env"]
        self.obs, self.info = self.env.reset()
        self._started()
        return False

    def _started(self) -> None:
        self.next_checkpoint = (self.step // self.every + 1) * self.every
        self.t_start, self.s_start = time.perf_counter(), self.step
        _truncate_log(self.run_dir / "log.csv", self.log_rows)
        if self.board is not None:
            self.board.open(self.step)

    def open_log(self):
        return _Log(self.run_dir / "log.csv", header=self.log_rows == 0)

    # -- one step ---------------------------------------------------------------------------
    def uniform(self, mask: np.ndarray) -> int:
        """A uniformly random valid action: the same draw as rng.choice(valid), cheaper."""
        valid = np.flatnonzero(mask)
        return int(valid[self.rng.integers(len(valid))])

    def act(self, obs: np.ndarray, info: dict) -> tuple[int, int]:
        """Line 12: a random valid action with probability epsilon, else the greedy one; an option may act
        instead (demonstrations). Returns (action, expert label or -1)."""
        x = self.cfg.exploration
        if self.linear_e:
            self.epsilon = max(x.end, x.start - (x.start - x.end) * self.step / self.linear_e)
        if self.team:  # every UAV at once
            return team.act(self, obs, info), -1
        mask = info["action_mask"]
        for cb in self.callbacks:
            proposal = cb.propose(self.step, info, self.uniform)
            if proposal is not None:
                return proposal
        if self.rng.random() < self.epsilon:
            return self.uniform(mask), -1
        q_obs = self.q_forward(obs)  # the estimate network's current weights, through numpy views
        q_obs[mask == 0] = -np.inf
        return int(q_obs.argmax()), -1

    def store(self, obs: np.ndarray, info: dict, action: int, expert: int) -> tuple[np.ndarray, bool, dict]:
        """Line 13: step the environment and save <s, a, r, s'> with the discount of its TD target: gamma on
        the step that completes the slot, 1 between the UAVs of a slot (0 after a termination)."""
        next_obs, reward, terminated, truncated, next_info = self.env.step(action)
        if not math.isfinite(reward):
            raise TrainingDiverged(f"step {self.step}: the reward is {reward}; check the scenario's reward weights")
        if self.team:  # a slot: every UAV's transition
            team.remember(self, obs, action, reward, next_obs, terminated, next_info)
        else:
            self._remember(obs, action, expert, reward, next_obs, terminated, next_info)
        self.episode_reward += reward
        if "mean_aoi" in next_info:  # the step completed a slot
            self.episode_aoi += next_info["mean_aoi"]
            self.n_slots += 1
        return next_obs, terminated or truncated, next_info

    def _remember(self, obs, action: int, expert: int, reward: float, next_obs, terminated: bool, next_info: dict) -> None:
        u = self.cfg.update
        ends_slot = "mean_aoi" in next_info
        discount = 0.0 if terminated else u.gamma if ends_slot else 1.0
        learn_r = reward
        parts = next_info.get("reward_parts", self.no_parts) if self.n_parts else None  # r(t)'s terms, 0 mid-slot
        for cb in self.callbacks:  # what the learner sees (shaping)
            learn_r, parts = cb.learner_reward(learn_r, parts, obs, next_obs, discount)
        self.memory.add(obs, action, learn_r * u.reward_scale, next_obs, discount, next_info["action_mask"], expert,
                        None if parts is None else parts * u.reward_scale)

    def learn(self) -> None:
        """Lines 14-15: every train_frequency steps a gradient step on a mini-batch's TD error
        (y = r + discount max_a' Q(s', a' | theta_2), update.py); theta_2 <- theta_1 every O steps."""
        u, step = self.cfg.update, self.step
        if step >= u.learning_starts and step % u.train_frequency == 0:
            batch = self.memory.sample(u.batch_size, self.rng)
            if u.lr_schedule == "linear":
                self.optimizer.lr = u.learning_rate * (1.0 - step / self.cfg.total_timesteps)
            self.optimizer.zero_grad()
            with torch.enable_grad():
                value = self.loss_fn(self.q, self.target, batch, self.demo_loss)
                value.backward()
            self.optimizer.step()
            self.loss = float(value.detach())
            if not np.isfinite(self.loss):
                raise TrainingDiverged(f"step {step}: the loss is {self.loss}; lower the learning rate or the reward scale")
        if step % u.target_network_frequency == 0:
            self.target.load_state_dict(self.q.state_dict())

    # -- episode ends, checkpoints, the end --------------------------------------------------
    def end_episode(self, log: _Log) -> bool:
        """The log row, the callbacks' hooks, and a checkpoint when one is due (True: one was taken)."""
        cfg = self.cfg
        self.episode += 1
        if not self.linear_e:
            self.epsilon = max(cfg.exploration.end, self.epsilon * cfg.exploration.decay)
        rate = (self.step - self.s_start) / max(time.perf_counter() - self.t_start, 1e-9)
        row = [self.step, self.episode, self.episode_reward, self.episode_aoi / max(self.n_slots, 1), self.epsilon,
               self.loss, round(rate, 1)]
        log.write(row)
        self.log_rows += 1
        self.episode_reward, self.episode_aoi, self.n_slots = 0.0, 0.0, 0
        for cb in self.callbacks:
            cb.on_log(row[2:], self.step)
            cb.on_episode_end(self.step, self.q, self.meta, cfg.total_timesteps)
        if self.step >= self.next_checkpoint and self.step < cfg.total_timesteps:
            self.snapshot(finished=False)
            self.next_checkpoint = (self.step // self.every + 1) * self.every
            return True
        return False

    def finish(self) -> None:
        for cb in self.callbacks:
            cb.on_finish(self.step, self.q, self.meta)
        self.snapshot(finished=True)

    def meta(self, finished: bool) -> dict:
        """What every checkpoint file says about the run (the network's spec rebuilds it)."""
        cfg = self.cfg
        return {  # the config through JSON: the same pickled bytes whether it came from a file or was built here
            "config": json.loads(json.dumps(cfg.to_dict())), "config_digest": cfg.digest(), "scenario_toml": self.scenario_toml,
            "predictor": self.predictor, "n_inputs": self.n_in, "n_actions": self.n_act, "network": self.q.spec(),
            "step": self.step, "episode": self.episode, "epsilon": self.epsilon, "log_rows": self.log_rows,
            "finished": finished,
        }

    def snapshot(self, finished: bool) -> None:
        meta = self.meta(finished)
        extra = {cb.key: cb.state_dict() for cb in self.callbacks if cb.key}
        checkpoint.save(self.run_dir, {
            **meta, **extra, "q": self.q.state_dict(), "target": self.target.state_dict(),
            "optimizer": self.optimizer.state_dict(), "replay": self.memory.state_dict(),
            "rng": {"numpy": self.rng.bit_generator.state, "torch": torch.get_rng_state(),
                    "env": self.env.np_random.bit_generator.state},
        })
        # the weights alone, for `--policy RUN_DIR` (a kill between the two files leaves the
        # policy one checkpoint behind; the next snapshot, or the resumed run's, catches up)
        checkpoint.save(self.run_dir, {**meta, "q": self.q.state_dict()}, checkpoint.POLICY_FILENAME)

    def result(self, finished: bool = False) -> TrainResult:
        return TrainResult(self.run_dir, self.step, self.episode, self.resumed_from, finished=finished)


class _Log:
    """log.csv, one row per episode, flushed at each (a context manager)."""

    def __init__(self, path: Path, header: bool) -> None:
        self.fh = path.open("a", newline="")
        self.writer = csv.writer(self.fh)
        if header:
            self.writer.writerow(LOG_FIELDS)

    def write(self, row: list) -> None:
        self.writer.writerow(row)
        self.fh.flush()

    def __enter__(self) -> _Log:
        return self

    def __exit__(self, *exc) -> None:
        self.fh.close()


def _device_cells(sc, view) -> np.ndarray:
    """The devices' grid cells as the state scales them: constants of the per-device network, so it
    needs a fixed layout."""
    from desim_uav.envs.features import cell_fraction

    if not sc.sim.fixed_world:
        raise DesimError("network.kind = 'device' needs sim.fixed_world = true: the device positions are part of it; "
                         "set it in the scenario or use --set network.kind=mlp")
    return cell_fraction(view.device_cell, sc.grid.cells)
def _check_same_run(ck: dict, cfg: DqnConfig, scenario_toml: str, predictor: str, run_dir: Path) -> None:
    if ck.get("config_digest") != cfg.digest():
        raise DesimError(f"{run_dir} holds a run with other settings; give a new --out folder or the same settings to resume")
    if ck.get("predictor") != predictor or ck.get("scenario_toml") != scenario_toml:
        raise DesimError(f"{run_dir} holds a run of another scenario or predictor; give a new --out folder")


def _truncate_log(path: Path, rows: int) -> None:
    """Keep the header and the first ``rows`` rows: what the last checkpoint had logged."""
    if not path.exists():
        return
    lines = path.read_text().splitlines(keepends=True)
    keep = lines[: rows + 1] if rows else []
    atomic_write_text(path, "".join(keep))
