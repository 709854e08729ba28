"""Simulation: run a policy against the model with exact belief tracking.

Each trial draws a true start state from b0 (optionally with some constants fixed: the
paper fixed the requested item during simulation only, while the agent still starts from
b0), then repeats: the policy picks an action at the belief, the model draws the next
state and the observation, the updater computes the next belief exactly.  A trial ends
in an absorbing state (every action keeps it, at reward 0) or after a number of steps.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..errors import UsageError
from ..model.access import PlanningModel
from .belief import Belief, initial_beliefs, state_value_mask, update
from .policy import AlphaVectorPolicy


@dataclass(frozen=True)
class Estimate:
    """A sample mean with its 95% confidence interval (normal approximation)."""

    mean: float
    half_width: float

    @staticmethod
    def of(samples: np.ndarray) -> Estimate:
        n = len(samples)
        mean = float(np.mean(samples)) if n else math.nan
        half = 1.96 * float(np.std(samples, ddof=1)) / math.sqrt(n) if n > 1 else math.inf
        return Estimate(mean, half)

    def __str__(self) -> str:
        if not math.isfinite(self.half_width):
            return f"{self.mean:.4f} (one trial: no confidence interval)"
        return f"{self.mean:.4f} ± {self.half_width:.4f}"


@dataclass(frozen=True)
class SimulationResult:
    trials: int
    discounted: Estimate
    undiscounted: Estimate
    steps: Estimate
    action_counts: dict[str, int]
    """How often each action was taken, over all trials."""
    reward_by_action: dict[str, float]
    """The undiscounted reward received with each action, per trial on average."""
    ended_absorbing: int
    """Trials that reached an absorbing state where the policy earns nothing and learns
    nothing any more (the others stopped at the step limit)."""
    returns: tuple[float, ...] = field(default=(), compare=False)
    """The undiscounted reward of each trial, in order (to compare distributions)."""

    def lines(self) -> list[str]:
        out = [f"trials: {self.trials} ({self.ended_absorbing} ended in an absorbing state)",
               f"discounted reward: {self.discounted}",
               f"undiscounted reward: {self.undiscounted}",
               f"steps: {self.steps}",
               "per action: count, mean reward per trial"]
        width = max((len(a) for a in self.action_counts), default=0)
        for action in sorted(self.action_counts, key=lambda a: -self.action_counts[a]):
            out.append(f"  {action:<{width}}  {self.action_counts[action]:>8d}  {self.reward_by_action[action]:>10.4f}")
        return out


def fixed_start(model: PlanningModel, assignments: Mapping[str, str]) -> dict[int, np.ndarray]:
    """Masks over each block's values consistent with CONSTANT=VALUE assignments (for the
    true start state only); observed variables may be fixed too (key -1: a mask over x)."""
    masks: dict[int, np.ndarray] = {}
    variables = (*model.observed, *model.hidden)
    for constant, value in assignments.items():
        variable = next((v for v in variables if constant in v.constants), None)
        if variable is None:
            names = [c for v in variables for c in v.constants]
            raise UsageError(f"{constant!r} is not a state constant of the model",
                             notes=["state constants: " + ", ".join(names[:20]) + (" ..." if len(names) > 20 else "")])
        position = variable.constants.index(constant)
        if all(combo[position] != value for combo in variable.assignments):
            values = sorted({combo[position] for combo in variable.assignments})
            raise UsageError(f"{value!r} is not a value of {constant}", notes=["values: " + ", ".join(values)])
        where, mask = state_value_mask(model, constant, value)
        masks[where] = masks[where] & mask if where in masks else mask
    return masks


def simulate(model: PlanningModel, policy: AlphaVectorPolicy, *, trials: int = 1000, steps: int = 100,
             seed: int = 0, start: Mapping[str, str] | None = None) -> SimulationResult:
    """Run `trials` simulations of `policy` (at most `steps` steps each)."""
    if trials < 1:
        raise UsageError(f"--trials must be at least 1, not {trials}")
    if steps < 1:
        raise UsageError(f"--steps must be at least 1, not {steps}")
    if policy.model is not model:
        raise UsageError("the policy belongs to another model")
    if seed < 0:
        raise UsageError(f"--seed must be a non-negative integer, not {seed}")
    rng = np.random.default_rng(seed)
    gamma = model.discount
    masks = fixed_start(model, start or {})
    starts = initial_beliefs(model)
    weights = np.array([p for p, _ in starts])
    if -1 in masks:
        weights = weights * np.array([masks[-1][b.x] for _, b in starts])
    if weights.sum() <= 0:
        fixed = ", ".join(f"{c}={v}" for c, v in (start or {}).items())
        raise UsageError(f"the initial belief gives {fixed} probability 0: no start state has these values",
                         notes=["--start fixes values that b0 makes possible (the paper fixed the requested item)"])
    absorbing: dict[tuple[int, int], bool] = {}
    discounted = np.zeros(trials)
    undiscounted = np.zeros(trials)
    lengths = np.zeros(trials)
    counts = dict.fromkeys(model.actions, 0)
    rewards = dict.fromkeys(model.actions, 0.0)
    ended = 0
    for trial in range(trials):
        index = int(rng.choice(len(starts), p=weights / weights.sum()))
        belief: Belief = starts[index][1]
        x = belief.x
        values = []
        for b, block in enumerate(belief.blocks):
            p = block * masks[b] if b in masks else block
            if p.sum() <= 0:
                fixed = ", ".join(f"{c}={v}" for c, v in (start or {}).items())
                raise UsageError(f"the initial belief gives {fixed} probability 0: no start state has these values",
                                 notes=["--start fixes values that b0 makes possible (the paper fixed the requested "
                                        "item)"])
            values.append(int(rng.choice(len(p), p=p / p.sum())))
        y = int(np.ravel_multi_index(tuple(values), model.block_shape)) if model.blocks else 0
        total = 0.0
        plain = 0.0
        step = 0
        for step in range(steps):
            key = (x, y)
            if key not in absorbing:
                absorbing[key] = model.is_absorbing(x, y)
            action = policy.action(belief)
            x2, y2, o, r = model.sample_step(rng, x, y, action)
            if absorbing[key] and r == 0.0:
                following = update(model, belief, action, x2, o)
                if following.key == belief.key:
                    # nothing changes any more: the state, the belief, the action, reward 0
                    ended += 1
                    break
            total += gamma ** step * r
            plain += r
            name = model.actions[action]
            counts[name] += 1
            rewards[name] += r
            belief = update(model, belief, action, x2, o)
            x, y = x2, y2
        else:
            step = steps
        discounted[trial] = total
        undiscounted[trial] = plain
        lengths[trial] = step
    used = {a: c for a, c in counts.items() if c}
    return SimulationResult(trials, Estimate.of(discounted), Estimate.of(undiscounted), Estimate.of(lengths), used,
                            {a: rewards[a] / trials for a in used}, ended, tuple(float(r) for r in undiscounted))
