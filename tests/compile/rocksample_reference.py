"""RockSample(n, k) written directly from its definition, in the shape of SARSOP's file.

Smith and Simmons (2004), with the conventions of SARSOP's
`examples/POMDPX/RockSample_7_8.pomdpx`: robot cells `s{x}{y}` and the absorbing `st`;
actions `amn ame ams amw ac0 ... as`; moving east off the grid reaches `st` with +10, any
other wall and a sample with no rock reach `st` with -100; sampling a good rock gives +10
and makes it bad, a bad rock -10; checking rock i reports its quality right with
probability p = round((1 + 2^(-d/20)) / 2, 6) (d the Euclidean distance) and wrong with
1 - p, at `st` `ogood`; every other action observes `ogood`.  Nothing here reads the pBC+
encoding, so the tests can compare the compiled model with this one, and this one with
SARSOP's file.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from pbcp_dd.model.factored import ACTION_PARENT, FactoredPomdp, Parent, Table, Variable

MAP_7_8 = ((0, 3), ((2, 0), (0, 1), (3, 1), (6, 3), (2, 4), (3, 4), (5, 5), (1, 6)))
"""The robot's start and the rocks of RockSample_7_8.pomdpx (its <Description>)."""

MAP_3_2 = ((0, 1), ((1, 0), (2, 2)))
"""The map of encodings/rocksample/map_3_2.pbcp."""


def accuracy(distance: float) -> float:
    """The probability that a check from `distance` reports the rock's quality right."""
    return round((1 + 2 ** (-distance / 20)) / 2, 6)


def rocksample(n: int, start: tuple[int, int], rocks: Sequence[tuple[int, int]], discount: float = 0.95) -> FactoredPomdp:
    """The factored RockSample(n, len(rocks)) of SARSOP's file."""
    k = len(rocks)
    cells = [(x, y) for x in range(n) for y in range(n)]
    robot = [f"s{x}{y}" for x, y in cells] + ["st"]
    st = len(cells)
    actions = ("amn", "ame", "ams", "amw", *(f"ac{i}" for i in range(k)), "as")
    checks = {4 + i: i for i in range(k)}
    sample = len(actions) - 1
    rock_at = {cell: i for i, cell in enumerate(rocks)}
    index = {cell: j for j, cell in enumerate(cells)}

    move = np.zeros((len(actions), len(robot), len(robot)))
    reward = np.zeros((len(actions), len(robot), *(2,) * k))
    for j, (x, y) in enumerate(cells):
        steps = {0: (x, y + 1), 1: (x + 1, y), 2: (x, y - 1), 3: (x - 1, y)}
        for a, (x1, y1) in steps.items():
            inside = 0 <= x1 < n and 0 <= y1 < n
            move[a, j, index[x1, y1] if inside else st] = 1.0
            if not inside:
                reward[a, j] = 10.0 if a == 1 else -100.0
        for a in checks:
            move[a, j, j] = 1.0
        if (x, y) in rock_at:
            move[sample, j, j] = 1.0
            i = rock_at[x, y]
            index_bad: list[slice | int] = [slice(None)] * k
            index_bad[i] = 0
            reward[(sample, j, *index_bad)] = -10.0
            index_bad[i] = 1
            reward[(sample, j, *index_bad)] = 10.0
        else:
            move[sample, j, st] = 1.0
            reward[sample, j] = -100.0
    move[:, st, st] = 1.0

    transitions = [Table((ACTION_PARENT, Parent.state("robot")), move, "robot")]
    for i, cell in enumerate(rocks):
        rock = np.zeros((len(actions), len(robot), 2, 2))
        rock[:, :, 0, 0] = rock[:, :, 1, 1] = 1.0
        if cell in index:
            rock[sample, index[cell], 1] = (1.0, 0.0)  # sampled: bad
        transitions.append(Table((ACTION_PARENT, Parent.state("robot"), Parent.state(f"rock{i}")), rock, f"rock{i}"))

    # obs_sensor over (action, robot', rock0', ..., rock(k-1)'), values (ogood, obad)
    sensor = np.zeros((len(actions), len(robot), *(2,) * k, 2))
    sensor[..., 0] = 1.0
    for a, i in checks.items():
        rx, ry = rocks[i]
        for j, (x, y) in enumerate(cells):
            p = accuracy(math.sqrt((x - rx) ** 2 + (y - ry) ** 2))
            for quality, right in ((0, 1), (1, 0)):  # bad -> obad right, good -> ogood right
                where: list[slice | int] = [slice(None)] * k
                where[i] = quality
                row = np.zeros(2)
                row[right] = p
                row[1 - right] = 1 - p
                sensor[(a, j, *where)] = row
    observations = [Table((ACTION_PARENT, Parent.next("robot"), *(Parent.next(f"rock{i}") for i in range(k))),
                          sensor, "obs_sensor")]

    initial_robot = np.zeros(len(robot))
    initial_robot[index[start]] = 1.0
    initial = [Table((), initial_robot, "robot"), *(Table((), np.array([0.5, 0.5]), f"rock{i}") for i in range(k))]
    rewards = [Table((ACTION_PARENT, Parent.state("robot"), *(Parent.state(f"rock{i}") for i in range(k))), reward)]

    variables = (Variable("robot", tuple(robot), ("robot",), tuple((v,) for v in robot), fully_observable=True),
                 *(Variable(f"rock{i}", ("bad", "good"), (f"rock{i}",), (("bad",), ("good",))) for i in range(k)))
    sensor_variable = Variable("obs_sensor", ("ogood", "obad"), ("obs_sensor",), (("ogood",), ("obad",)))
    return FactoredPomdp(discount, actions, variables, (sensor_variable,), tuple(initial), tuple(transitions),
                         tuple(observations), tuple(rewards))
