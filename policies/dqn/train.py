"""DQN training, top to bottom (Algorithms 1 and 2 of the paper; CleanRL's layout).

The agent acts on :class:`desim_uav.envs.UavAoIEnv`: the state of Sec. V-A.1
(AoI, UAV positions, Delta_u, the predictor's activity; the predictor decides
FA-DRL, Bayes-DRL, LSTM-DRL or genie-DRL), one UAV's (device, move) per
environment step, and the reward of eq. (reward_function), paid on the step
that completes the slot. Discounting is per slot: a transition between two
UAVs of the same slot has discount 1, the one that completes the slot gamma
(the paper's MDP has one step per slot; docs/MODEL.md L1).

The options that are not Algorithm 1 (demonstrations, reward shaping, held-out
selection, TensorBoard) are callbacks (``policies/dqn/callbacks.py``): the loop
calls their hooks and knows nothing else about them. Reward decomposition
(``decompose``) changes what the replay memory stores and the loss
(``update.td_loss_decomposed``), not the loop's order.

Checkpoints are taken at episode boundaries, where the environment's whole
state is its random generator (a running SimPy episode holds generator frames,
which cannot be saved): the first boundary after every 1/``checkpoints`` of the
steps, and at the end. Re-running with the same folder resumes from the last
one and gives, on CPU, the same network as an uninterrupted run.
"""

from __future__ import annotations

import csv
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
from policies.dqn import checkpoint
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


def _env(scenario, predictor: str, horizon: int):
    from desim_uav.envs import UavAoIEnv

    return UavAoIEnv(scenario=scenario, predictor=predictor, horizon=horizon)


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
    sc = load_scenario(scenario)
    torch.set_num_threads(1)
    cfg = config

    # -- Algorithm 1, lines 1-2: devices, the state, epsilon, gamma, alpha, O -----------
    env = _env(sc, predictor, cfg.horizon)
    n_in = int(env.observation_space.shape[0])
    n_act = int(env.action_space.n)
    torch.manual_seed(cfg.seed)
    cells = _device_cells(sc, env, "network=device", "--set network=mlp") if cfg.network == "device" else None
    net = (cfg.network, n_in, n_act, cfg.hidden, cfg.device_width, cells, cfg.move_features, sc.grid.cells,
           cfg.decompose)
    q = build_q_network(*net)  # estimate network, theta_1
    target = build_q_network(*net)  # target network, theta_2
    target.load_state_dict(q.state_dict())
    optimizer = FlatAdam(q, cfg.learning_rate)  # Adam (Table I), over one flat buffer: optim.py
    demo_steps = cfg.demo_steps if cfg.demo != "none" else 0  # demonstrations (demo.py, option)
    n_parts = env.core.n_devices + 1 if cfg.decompose else 0  # r(t)'s terms (reward decomposition, option)
    env.core.decompose = bool(n_parts)
    no_parts = np.zeros(n_parts)  # a mid-slot step's terms (read only: memory.add copies it)
    memory = ReplayBuffer(min(cfg.buffer_size, cfg.total_timesteps), n_in, n_act, keep=demo_steps, n_parts=n_parts)
    rng = np.random.default_rng(cfg.seed)
    step, episode, epsilon, log_rows = 0, 0, cfg.start_e, 0
    scenario_toml = dump_toml(sc, with_docs=False)

    # -- the options, as callbacks (callbacks.py): each hooks into the loop below only where it is on
    callbacks: list[Callback] = []
    if demo_steps:  # the first demo_steps steps acted by greedy (demo.py)
        callbacks.append(Demonstrations(cfg.demo, env.core, demo_steps))
    if cfg.shaping:  # potential-based shaping of the learner's rewards (shaping.py)
        callbacks.append(Shaping(cfg.shaping, env.core.layout, sc.aoi.a_max))
    if cfg.eval_every:  # held-out evaluations and best.pt (selection.py)
        callbacks.append(BestSelector(sc, predictor, cfg.eval_every, cfg.eval_episodes, cfg.eval_slots, run_dir, n_in))
    if board is not None:
        callbacks.append(board)
    resumed_from = 0
    if (run_dir / checkpoint.FILENAME).exists():
        ck = checkpoint.load(run_dir)
        _check_same_run(ck, cfg, scenario_toml, predictor, run_dir)
        q.load_state_dict(ck["q"])
        target.load_state_dict(ck["target"])
        optimizer.load_state_dict(ck["optimizer"])
        memory.load_state_dict(ck["replay"])
        rng.bit_generator.state = ck["rng"]["numpy"]
        torch.set_rng_state(ck["rng"]["torch"])
        step, episode, epsilon, log_rows = ck["step"], ck["episode"], ck["epsilon"], ck["log_rows"]
        for cb in callbacks:
            if cb.key:
                cb.load_state_dict(ck[cb.key])
        resumed_from = step
        if ck.get("finished"):
            return TrainResult(run_dir, step, episode, resumed_from, finished=True)
        env.reset(seed=0)  # builds the environment, then its generator is put back
        env.np_random.bit_generator.state = ck["rng"]["env"]
        obs, info = env.reset()
    else:
        run_dir.mkdir(parents=True, exist_ok=True)
        atomic_write_text(run_dir / "scenario.toml", scenario_toml)
        atomic_write_text(run_dir / "config.json", json.dumps({"predictor": predictor, **cfg.to_dict()}, indent=2) + "\n")
        for stale in (BEST_FILENAME, EVAL_LOG):  # a fresh start: nothing of an abandoned run may act or show
            (run_dir / stale).unlink(missing_ok=True)
        obs, info = env.reset(seed=cfg.seed)
    log_path = run_dir / "log.csv"
    _truncate_log(log_path, log_rows)
    if board is not None:
        board.open(step)
    q_forward = q.numpy_forward()
    demo_loss = (cfg.demo_margin, cfg.demo_weight) if demo_steps else None
    loss_fn = td_loss_decomposed if cfg.decompose else td_loss  # per part of r(t) when decomposed (update.py)

    def gradient_step(batch) -> float:
        optimizer.zero_grad()
        with torch.enable_grad():
            value = loss_fn(q, target, batch, demo_loss)
            value.backward()
        optimizer.step()
        return float(value.detach())

    linear_e = cfg.exploration_fraction * cfg.total_timesteps if cfg.epsilon_schedule == "linear" else 0.0
    every = max(1, cfg.total_timesteps // cfg.checkpoints)
    next_checkpoint = (step // every + 1) * every
    loss_value, episode_reward, episode_aoi, n_slots = float("nan"), 0.0, 0.0, 0
    t_start, s_start = time.perf_counter(), step
    ran = 0

    def uniform(mask) -> int:
        """A uniformly random valid action: the same draw as rng.choice(valid), cheaper."""
        valid = np.flatnonzero(mask)
        return int(valid[rng.integers(len(valid))])

    def run_meta(finished: bool) -> dict:
        return {
            "config": cfg.to_dict(), "config_digest": cfg.digest(), "scenario_toml": scenario_toml,
            "predictor": predictor, "n_inputs": n_in, "n_actions": n_act,
            "step": step, "episode": episode, "epsilon": epsilon, "log_rows": log_rows, "finished": finished,
        }

    def snapshot(finished: bool) -> None:
        meta = run_meta(finished)
        extra = {cb.key: cb.state_dict() for cb in callbacks if cb.key}
        checkpoint.save(run_dir, {
            **meta, **extra, "q": q.state_dict(), "target": target.state_dict(), "optimizer": optimizer.state_dict(),
            "replay": memory.state_dict(),
            "rng": {"numpy": rng.bit_generator.state, "torch": torch.get_rng_state(),
                    "env": env.np_random.bit_generator.state},
        })
        # the weights alone, for `--policy RUN_DIR` (a kill between the two files leaves the
        # policy one checkpoint behind; the next snapshot, or the resumed run's, catches up)
        checkpoint.save(run_dir, {**meta, "q": q.state_dict()}, checkpoint.POLICY_FILENAME)

    with log_path.open("a", newline="") as fh:
        log = csv.writer(fh)
        if log_rows == 0:
            log.writerow(LOG_FIELDS)
        # -- Algorithm 1, lines 10-19: episodes of steps ---------------------------------
        while step < cfg.total_timesteps:
            # line 12: a random valid action with probability epsilon, else the greedy one
            if linear_e:
                epsilon = max(cfg.end_e, cfg.start_e - (cfg.start_e - cfg.end_e) * step / linear_e)
            mask = info["action_mask"]
            expert = -1
            proposal = next((p for cb in callbacks if (p := cb.propose(step, info, uniform)) is not None), None)
            if proposal is not None:  # an option acts instead (demonstrations)
                action, expert = proposal
            elif rng.random() < epsilon:
                action = uniform(mask)
            else:  # the estimate network's current weights, read through numpy views
                q_obs = q_forward(obs)
                q_obs[mask == 0] = -np.inf
                action = int(q_obs.argmax())
            next_obs, reward, terminated, truncated, next_info = env.step(action)
            if not math.isfinite(reward):
                raise TrainingDiverged(f"step {step}: the reward is {reward}; check the scenario's reward weights")
            # line 13: save <s, a, r, s'> in the replay memory, with the discount of its TD target:
            # gamma on the step that completes the slot, 1 between the UAVs of a slot (0 after a termination)
            discount = 0.0 if terminated else cfg.gamma if "mean_aoi" in next_info else 1.0
            learn_r = reward
            parts = next_info.get("reward_parts", no_parts) if n_parts else None  # r(t)'s terms, 0 mid-slot
            for cb in callbacks:  # what the learner sees (shaping)
                learn_r, parts = cb.learner_reward(learn_r, parts, obs, next_obs, discount)
            memory.add(obs, action, learn_r * cfg.reward_scale, next_obs, discount, next_info["action_mask"], expert,
                       None if parts is None else parts * cfg.reward_scale)
            episode_reward += reward
            if "mean_aoi" in next_info:
                episode_aoi += next_info["mean_aoi"]
                n_slots += 1
            # lines 14-15: sample a mini-batch and take a gradient step on the TD error
            if step >= cfg.learning_starts and step % cfg.train_frequency == 0:
                # (y = r + discount max_a' Q(s', a' | theta_2); gradient_step above)
                batch = memory.sample(cfg.batch_size, rng)
                if cfg.lr_schedule == "linear":
                    optimizer.lr = cfg.learning_rate * (1.0 - step / cfg.total_timesteps)
                loss_value = gradient_step(batch)
                if not np.isfinite(loss_value):
                    raise TrainingDiverged(f"step {step}: the loss is {loss_value}; lower the learning rate or the reward scale")
            # line 15: theta_2 <- theta_1 every O steps
            if step % cfg.target_network_frequency == 0:
                target.load_state_dict(q.state_dict())
            step += 1
            ran += 1
            obs, info = next_obs, next_info
            if progress is not None and step % 256 == 0:
                progress(step, cfg.total_timesteps)
            if terminated or truncated:
                episode += 1
                if not linear_e:
                    epsilon = max(cfg.end_e, epsilon * cfg.e_decay)
                rate = (step - s_start) / max(time.perf_counter() - t_start, 1e-9)
                row = [step, episode, episode_reward, episode_aoi / max(n_slots, 1), epsilon, loss_value, round(rate, 1)]
                log.writerow(row)
                fh.flush()
                log_rows += 1
                episode_reward, episode_aoi, n_slots = 0.0, 0.0, 0
                for cb in callbacks:
                    cb.on_log(row[2:], step)
                    cb.on_episode_end(step, q, run_meta, cfg.total_timesteps)
                if step >= next_checkpoint and step < cfg.total_timesteps:
                    snapshot(finished=False)
                    next_checkpoint = (step // every + 1) * every
                    if pause is not None and pause():
                        return TrainResult(run_dir, step, episode, resumed_from)
                obs, info = env.reset()
            if stop_after is not None and ran >= stop_after:
                return TrainResult(run_dir, step, episode, resumed_from)
    for cb in callbacks:
        cb.on_finish(step, q, run_meta)
    snapshot(finished=True)
    if progress is not None:
        progress(step, cfg.total_timesteps)
    return TrainResult(run_dir, step, episode, resumed_from, finished=True)


def _device_cells(sc, env, setting: str, fix: str) -> np.ndarray:
    """The devices' grid cells as the state scales them: constants of the per-device network, so
    ``setting`` needs a fixed layout (``fix``: how to do without it)."""
    from desim_uav.envs.features import cell_fraction

    if not sc.sim.fixed_world:
        raise DesimError(f"{setting} needs sim.fixed_world = true: the device positions are part of it; "
                         f"set it in the scenario or use {fix}")
    return cell_fraction(env.core.device_cell, sc.grid.cells)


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
