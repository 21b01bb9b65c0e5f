"""The three scales every figure script runs at: ``smoke``, ``quick`` and ``paper`` (paper_figures/README.md).

* ``smoke`` exercises every code path in seconds (the test suite runs it);
  its numbers mean nothing.
* ``quick`` regenerates the whole set on 2 CPU cores (its measured wall
  time: docs/REPRODUCTION.md); docs/REPRODUCTION.md, docs/results/ and the
  committed images come from it.
* ``paper`` is the paper's scale, Table I's 50 000 training episodes per
  agent. It is documented, not run here: :func:`estimate_seconds` gives its
  time from measured per-step costs.

One DQN training step is one UAV's decision, so an episode of ``horizon``
slots with U UAVs is ``horizon * U`` steps.
"""

from __future__ import annotations

from dataclasses import dataclass

from desim_uav.errors import DesimError

#: the (zeta_1, zeta_2) settings the paper names in Sec. VI for Fig. 9
PAPER_ZETA_GRID = ((0.0, 0.0), (0.0, 1000.0), (25.0, 500.0), (100.0, 0.0), (100.0, 1000.0))


@dataclass(frozen=True)
class Profile:
    """Every size knob of the figure scripts."""

    name: str
    scenario: str = "paper"
    """preset or TOML file of Figs. 8, 9 and Tables II, III (D = 10, U = 2 in the paper)"""
    seed: int = 0
    """seed of the LSTM's weights (Fig. 4a, Table II)"""
    train_seeds: tuple[int, ...] = (0,)
    """training seeds: one DRL agent per seed and setting; Figs. 8 and 9 report across them (the training
    seed is the unit of their intervals), Fig. 4b and Table II's timing use the first"""
    recipe: str = "tuned"
    """DQN settings (``train --recipe``): 'tuned' learns the schedules on our model, 'table1' is the
    paper's Table I (docs/MODEL.md#recipes); the profile's horizon and learning_starts apply on top"""
    learner: str = "central"
    """who learns the DRL agents (``DqnConfig.learner``, docs/MODEL.md#learners): 'central', the paper's one DQN
    deciding for the UAVs in turn; 'independent' or 'vdn', every UAV its own agent (``figures --learner``)"""
    zeta: tuple[float, float] = (25.0, 500.0)
    """(zeta_1, zeta_2) of Figs. 4b, 8 and Table III (the paper's optimised values)"""
    train_episodes: int = 75
    """DQN training episodes per agent (Table I: 50 000)"""
    horizon: int = 200
    """slots per training episode, and per DQN test episode in Table II"""
    learning_starts: int = 1000
    """DQN steps of pure exploration before the first update"""
    selection_slots: int = 2000
    """slots per held-out evaluation of the recipe's best-weights selection (``eval_slots``; docs/MODEL.md#selected-weights)"""
    eval_slots: int = 2000
    """slots per evaluation run (Figs. 8, 9)"""
    eval_seed: int = 1000
    """first evaluation seed; replication r uses eval_seed + r (training never sees them)"""
    replications: int = 5
    """evaluation runs per policy in Fig. 8"""
    drl_predictors: tuple[str, ...] = ("fa", "lstm", "genie", "bayes")
    """predictors of the DRL agents of Fig. 8 and Tables II, III (FA-, LSTM-, genie-, Bayes-DRL)"""
    fig9_predictors: tuple[str, ...] = ("fa", "lstm")
    """predictors of Fig. 9's agents"""
    zeta_grid: tuple[tuple[float, float], ...] = PAPER_ZETA_GRID
    """(zeta_1, zeta_2) settings of Fig. 9, one FA-DRL and one LSTM-DRL agent each"""
    fig9_replications: int = 3
    """evaluation runs per agent in Fig. 9"""
    fa_traces: int = 2000
    """independent traces averaged in Fig. 4a's MSE curves"""
    fa_trace_slots: int = 60
    """slots per Fig. 4a trace"""
    lstm_train_slots: int = 10_000
    """activity slots the LSTM trains on (Fig. 4a's loss curves, Table II, and LSTM-DRL's online
    predictor through the scenario's observation.lstm_train_slots)"""
    lstm_max_epochs: int = 400
    """upper bound on LSTM epochs (early stopping on the validation loss)"""
    table2_slots: int = 20_000
    """slots of the Table II trace; the LSTM trains on the first lstm_train_slots, all score on the rest"""
    dqn_test_episodes: int = 10
    """timed DQN test episodes per predictor in Table II (median reported)"""
    fig4b_slots: int = 200
    """slots of the trajectories drawn in Fig. 4b"""
    fig4b_predictor: str = "fa"
    """predictor of the DRL agent drawn in Fig. 4b (the paper shows LSTM-DRL)"""
    table3_rows: int = 6
    """rows of Table III (the paper: episodes 1, 2000, ..., 10000)"""

    def train_steps(self, n_uavs: int) -> int:
        return self.train_episodes * self.horizon * n_uavs


#: smoke's online LSTM (LSTM-DRL) trains on lstm_train_slots = 1024 slots (the scenario's
#: observation.lstm_train_slots), so every predictor runs in seconds.
SMOKE = Profile(
    name="smoke", train_episodes=4, horizon=50, learning_starts=100, eval_slots=200, selection_slots=100, replications=2,
    zeta_grid=((0.0, 0.0), (25.0, 500.0)), fig9_replications=2, fa_traces=8, fa_trace_slots=30,
    lstm_train_slots=1024, lstm_max_epochs=2, table2_slots=1600, dqn_test_episodes=2, fig4b_slots=50, table3_rows=3,
    train_seeds=(0, 1),
)
QUICK = Profile(name="quick", train_episodes=150, eval_slots=4000, replications=10, train_seeds=(0, 1, 2))
PAPER = Profile(
    name="paper", train_episodes=50_000, eval_slots=5000, replications=10, fig9_replications=10,
    train_seeds=(0, 1, 2, 3, 4),
    fa_traces=10_000, fa_trace_slots=60, table2_slots=200_000, dqn_test_episodes=30, fig4b_predictor="lstm",
)
PROFILES = {p.name: p for p in (SMOKE, QUICK, PAPER)}

#: DQN training speed on the paper scenario (D = 10, U = 2) with the 'tuned' recipe (per-device
#: network with post-move distances, decomposed Q, its held-out evaluations included), environment
#: steps per second: the rate in the last row of each Fig. 8 agent's log.csv in a quick run with two
#: figure processes and two other trainings sharing the 2 cores (575-705).
MEASURED_STEPS_PER_S = {"fa": 576.0, "bayes": 705.0, "genie": 690.0, "lstm": 594.0}
#: evaluation cost per simulated slot (s): baselines (desim-uav bench: 53-77 k slots/s), and the
#: DQN test episodes of Table II (per-device network: FA-/Bayes-DRL 0.32-0.33 ms, LSTM-DRL 0.41 ms
#: per slot on a shared machine; the LSTM's one-off training per traffic model is counted in 'lstm')
MEASURED_S_PER_SLOT = {"baseline": 2e-5, "drl": 3.3e-4, "lstm": 1.05e-3}


def get_profile(name: str) -> Profile:
    if name not in PROFILES:
        raise DesimError(f"unknown profile {name!r}; choose one of {', '.join(PROFILES)}")
    return PROFILES[name]


def agents_needed(p: Profile) -> dict[str, int]:
    """Agents trained per predictor for the whole set (shared agents counted once), over every training seed."""
    base = dict.fromkeys(("fa", "lstm", "genie", "bayes"), 0)
    for pred in p.drl_predictors:  # Fig. 8, Tables II and III
        base[pred] += 1
    for pred in p.fig9_predictors:
        base[pred] += sum(1 for z in p.zeta_grid if tuple(z) != tuple(p.zeta) or pred not in p.drl_predictors)
    base = {pred: n * len(p.train_seeds) for pred, n in base.items()}
    base[p.fig4b_predictor] += 1  # Fig. 4b's scenario, its first training seed
    return base


def estimate_seconds(p: Profile, n_uavs: int = 2) -> float:
    """Rough wall time of the whole set on one core, from the measured per-step costs above.

    Training dominates: sum over agents of train_steps / steps_per_s; then the
    evaluations of Figs. 8 and 9 (slots x replications x cost per slot).
    """
    steps = p.train_steps(n_uavs)
    train = sum(n * steps / MEASURED_STEPS_PER_S[pred] for pred, n in agents_needed(p).items())
    c = MEASURED_S_PER_SLOT
    cost = {pred: c["lstm"] if pred == "lstm" else c["drl"] for pred in ("fa", "lstm", "genie", "bayes")}
    k = len(p.train_seeds)
    fig8 = p.eval_slots * p.replications * (4 * c["baseline"] + k * sum(cost[q] for q in p.drl_predictors))
    fig9 = p.eval_slots * p.fig9_replications * len(p.zeta_grid) * k * sum(cost[q] for q in p.fig9_predictors)
    return train + fig8 + fig9


def describe(p: Profile) -> str:
    sec = estimate_seconds(p)
    hours = sec / 3600
    when = f"≈ {sec:.0f} s" if sec < 120 else f"≈ {sec / 60:.0f} min" if hours < 2 else f"≈ {hours:.0f} h ({hours / 24:.1f} days)"
    return (f"{p.name}: {p.train_episodes} training episodes of {p.horizon} slots per agent, "
            f"{len(p.train_seeds)} training seed{'s' if len(p.train_seeds) > 1 else ''}, "
            f"{p.replications} x {p.eval_slots}-slot evaluations, {len(p.zeta_grid)} zeta settings; {when} on one core")
