"""How the figures look and read: the baselines, display names, colours, number format and captions."""

from __future__ import annotations

import math

from paper_figures.profiles import Profile

#: the baselines of Figs. 8 and 9, RW first (the paired reference)
BASELINES = ("random", "tdma", "greedy@fa", "genie")

#: display names: the paper's where it has one
LABELS = {
    "random": "RW",
    "tdma": "TDMA",
    "greedy@fa": "greedy-AoI (FA)",
    "genie": "greedy-genie",
    "fa": "FA-DRL",
    "lstm": "LSTM-DRL",
    "bayes": "Bayes-DRL",
    "genie-drl": "genie-DRL",
}
COLORS = {
    "RW": "tab:gray", "TDMA": "tab:brown", "greedy-AoI (FA)": "tab:olive", "greedy-genie": "tab:pink",
    "FA-DRL": "tab:blue", "LSTM-DRL": "tab:red", "Bayes-DRL": "tab:purple", "genie-DRL": "tab:green",
}


def caption(profile: Profile, replications: int | None = None, slots: int | None = None, extra: str = "",
            dqn: bool = True) -> str:
    """The line under each figure: profile, seeds, replications, training budget."""
    parts = [f"profile {profile.name}"]
    if replications:
        parts.append(f"{replications} replications x {slots} slots, seeds {profile.eval_seed}..{profile.eval_seed + replications - 1}, "
                     "shaded / error bars: 95% t-intervals")
    if dqn:
        who = "" if profile.learner == "central" else f" ({profile.learner} learners, every UAV its own agent)"
        parts.append(f"DQN{who} {profile.train_episodes} episodes x {profile.horizon} slots, "
                     f"training seeds {', '.join(map(str, profile.train_seeds))}")
    if extra:
        parts.append(extra)
    return "; ".join(parts)


def fmt(x: float, digits: int = 4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return f"{x:.{digits}g}"
