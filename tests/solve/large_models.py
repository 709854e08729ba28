"""Generators of large factored POMDPs for the solver's scale tests and benchmarks.

:func:`target_search` is a search-and-collect domain of 10^7 states whose belief does not
factor: a robot on a G x G grid (its position fully observable) looks for two targets
hidden at two distinct spots of a 4 x 4 lattice (the exclusion correlates them) with a
sensor whose bias is unknown (the bias correlates what every reading says about both).
``sense`` pings strongly when a target lies in the robot's zone (the grid is cut into
4 x 4 zones, one spot each), with an accuracy that depends on the bias; ``collect`` on a
spot with an uncollected target earns 10 and marks it collected, elsewhere it costs 1.

Tables stay small because the grid position is read through derived, fully observable
variables: the spot row (or none) and zone row of the robot's row, the same for columns.
"""

from __future__ import annotations

import itertools

import numpy as np

from pbcp_dd.model.factored import ACTION_PARENT, FactoredPomdp, Parent, Table, Variable

ACTIONS = ("north", "south", "east", "west", "sense", "collect")


def _variable(name: str, values: list[str], observed: bool = False) -> Variable:
    return Variable(name, tuple(values), (name,), tuple((v,) for v in values), observed)


def target_search(grid: int = 110, lattice: int = 4, biases: int = 3, discount: float = 0.95) -> FactoredPomdp:
    """The model (grid**2 * (lattice**2 + 1)**2 * biases states in the product space)."""
    if grid < 2 * lattice:
        raise ValueError("the grid is too small for the lattice")
    spots = [f"s{i}{j}" for i in range(lattice) for j in range(lattice)]
    target_values = [*spots, "done"]
    spot_lines = [int((2 * k + 1) * grid / (2 * lattice)) for k in range(lattice)]
    zone_of = [min(lattice - 1, r * lattice // grid) for r in range(grid)]
    row = _variable("row", [f"r{r}" for r in range(grid)], True)
    col = _variable("col", [f"c{c}" for c in range(grid)], True)
    line_values = [*(f"l{k}" for k in range(lattice)), "off"]
    spot_row = _variable("spotRow", line_values, True)
    spot_col = _variable("spotCol", line_values, True)
    zone_values = [f"z{k}" for k in range(lattice)]
    zone_row = _variable("zoneRow", zone_values, True)
    zone_col = _variable("zoneCol", zone_values, True)
    t1 = _variable("target1", target_values)
    t2 = _variable("target2", target_values)
    bias = _variable("bias", [f"b{k}" for k in range(biases)])
    ping = _variable("ping", ["none", "weak", "strong"])
    n_a, n_t = len(ACTIONS), len(target_values)

    def moved(position: int, action: str, axis: str) -> int:
        step = {"row": {"north": -1, "south": 1}, "col": {"west": -1, "east": 1}}[axis].get(action, 0)
        return min(grid - 1, max(0, position + step))

    def line(position: int) -> int:
        return spot_lines.index(position) if position in spot_lines else lattice

    transitions = []
    initial = []
    for axis, variable, line_var, zone_var in (("row", row, spot_row, zone_row), ("col", col, spot_col, zone_col)):
        position = np.zeros((n_a, grid, grid))
        lines = np.zeros((n_a, grid, lattice + 1))
        zones = np.zeros((n_a, grid, lattice))
        for a, action in enumerate(ACTIONS):
            for p in range(grid):
                q = moved(p, action, axis)
                position[a, p, q] = 1.0
                lines[a, p, line(q)] = 1.0
                zones[a, p, zone_of[q]] = 1.0
        parents = (ACTION_PARENT, Parent.state(variable.name))
        transitions += [Table(parents, position, variable.name), Table(parents, lines, line_var.name),
                        Table(parents, zones, zone_var.name)]
        start = grid // 2
        initial += [Table((), np.eye(grid)[start], variable.name),
                    Table((), np.eye(lattice + 1)[line(start)], line_var.name),
                    Table((), np.eye(lattice)[zone_of[start]], zone_var.name)]
    # a target is collected where the robot stands on its spot
    for target in (t1, t2):
        table = np.zeros((n_a, lattice + 1, lattice + 1, n_t, n_t))
        for a, r, c, t in itertools.product(range(n_a), range(lattice + 1), range(lattice + 1), range(n_t)):
            here = r < lattice and c < lattice and t == r * lattice + c
            table[a, r, c, t, n_t - 1 if ACTIONS[a] == "collect" and here else t] = 1.0
        transitions.append(Table((ACTION_PARENT, Parent.state("spotRow"), Parent.state("spotCol"),
                                  Parent.state(target.name)), table, target.name))
    transitions.append(Table((Parent.state("bias"),), np.eye(biases), "bias"))
    # b0: two distinct spots, uniformly; the bias uniform
    first = np.zeros(n_t)
    first[: n_t - 1] = 1.0 / (n_t - 1)
    second = np.zeros((n_t, n_t))
    for t in range(n_t - 1):
        second[t, [u for u in range(n_t - 1) if u != t]] = 1.0 / (n_t - 2)
    second[n_t - 1, n_t - 1] = 1.0
    initial += [Table((), first, "target1"), Table((Parent.state("target1"),), second, "target2"),
                Table((), np.full(biases, 1.0 / biases), "bias")]
    # the ping: after sense, strong with probability hit[b] if a target is in the robot's zone
    hit = np.linspace(0.9, 0.6, biases)
    false_alarm = np.linspace(0.05, 0.25, biases)
    obs = np.zeros((n_a, lattice, lattice, n_t, n_t, biases, 3))
    for a, zr, zc, u, v, b in itertools.product(range(n_a), range(lattice), range(lattice), range(n_t), range(n_t), range(biases)):
        if ACTIONS[a] != "sense":
            obs[a, zr, zc, u, v, b, 0] = 1.0
            continue
        inside = any(t < n_t - 1 and t == zr * lattice + zc for t in (u, v))
        strong = hit[b] if inside else false_alarm[b]
        obs[a, zr, zc, u, v, b] = [0.0, 1.0 - strong, strong]
    observations = (Table((ACTION_PARENT, Parent.next("zoneRow"), Parent.next("zoneCol"), Parent.next("target1"),
                           Parent.next("target2"), Parent.next("bias")), obs, "ping"),)
    # rewards: collecting on a spot with a target, the costs of collecting elsewhere and of sensing
    reward = np.zeros((n_a, lattice + 1, lattice + 1, n_t, n_t))
    for a, r, c, u, v in itertools.product(range(n_a), range(lattice + 1), range(lattice + 1), range(n_t), range(n_t)):
        if ACTIONS[a] == "collect":
            here = r < lattice and c < lattice
            spot = r * lattice + c
            found = here and (u == spot or v == spot)
            reward[a, r, c, u, v] = 10.0 if found else (0.0 if u == v == n_t - 1 else -1.0)
        elif ACTIONS[a] == "sense":
            reward[a, r, c, u, v] = 0.0 if u == v == n_t - 1 else -0.5
    rewards = (Table((ACTION_PARENT, Parent.state("spotRow"), Parent.state("spotCol"), Parent.state("target1"),
                      Parent.state("target2")), reward),)
    variables = (row, spot_row, zone_row, col, spot_col, zone_col, t1, t2, bias)
    order = {v.name: i for i, v in enumerate(variables)}
    return FactoredPomdp(
        discount=discount, actions=ACTIONS, state_variables=variables, observation_variables=(ping,),
        initial=tuple(sorted(initial, key=lambda t: order[t.child or ""])),
        transitions=tuple(sorted(transitions, key=lambda t: order[t.child or ""])),
        observations=observations, rewards=rewards,
        notes=(f"target search on a {grid} x {grid} grid",))


def consistent_states(grid: int = 110, lattice: int = 4, biases: int = 3) -> int:
    """States whose derived variables agree with the position (the reachable kind)."""
    return grid * grid * (lattice * lattice + 1) ** 2 * biases


REPAIR_ACTIONS = ("left", "right", "test", "listen", "repair")


def network_repair(components: int = 24, zone_size: int = 3, discount: float = 0.95) -> FactoredPomdp:
    """A technician walks along a line of components looking for faults and repairing them.

    Two incidents (hidden, each in one zone of `zone_size` adjacent components, or none)
    made each component of their zones fail with probability 1/2; components elsewhere
    work.  The faults are therefore correlated (through the incidents), and the belief is
    not a product of component beliefs.  ``test`` reads the component at the technician's
    position (right with probability 0.85); ``listen`` hears the alarm of the technician's
    zone, which sounds (0.9, else 0.1) when a component of that zone is faulty; ``repair``
    fixes the component at the position.  Every faulty component costs 1 per step, a repair
    1 more.  The product space has components · (zones + 1)^2 · 2^components states (3.3e10
    by default); the hidden states reachable from b0 are at most (zones + 1)^2 · 2^(2 · zone_size).
    """
    if components % zone_size:
        raise ValueError("the zones must divide the components")
    zones = components // zone_size
    tech = _variable("tech", [f"p{i}" for i in range(components)], True)
    incident_values = ["none", *(f"z{z}" for z in range(zones))]
    incidents = [_variable(f"incident{k}", incident_values) for k in (1, 2)]
    parts = [_variable(f"comp{i}", ["ok", "faulty"]) for i in range(components)]
    readings = [_variable(f"reading{i}", ["none", "ok", "faulty"]) for i in range(components)]
    alarms = [_variable(f"alarm{z}", ["none", "quiet", "sounds"]) for z in range(zones)]
    n_a = len(REPAIR_ACTIONS)
    move = np.zeros((n_a, components, components))
    for a, action in enumerate(REPAIR_ACTIONS):
        for p in range(components):
            q = p - 1 if action == "left" else p + 1 if action == "right" else p
            move[a, p, min(components - 1, max(0, q))] = 1.0
    transitions = [Table((ACTION_PARENT, Parent.state("tech")), move, "tech")]
    for incident in incidents:
        transitions.append(Table((Parent.state(incident.name),), np.eye(len(incident_values)), incident.name))
    initial = [Table((), np.eye(components)[components // 2], "tech")]
    prior = np.array([0.2, *([0.8 / zones] * zones)])
    initial += [Table((), prior, incident.name) for incident in incidents]
    for i, part in enumerate(parts):
        table = np.zeros((n_a, components, 2, 2))
        for a, p, v in itertools.product(range(n_a), range(components), range(2)):
            fixed = REPAIR_ACTIONS[a] == "repair" and p == i
            table[a, p, v, 0 if fixed else v] = 1.0
        transitions.append(Table((ACTION_PARENT, Parent.state("tech"), Parent.state(part.name)), table, part.name))
        start = np.zeros((len(incident_values), len(incident_values), 2))
        zone = 1 + i // zone_size
        for u, w in itertools.product(range(len(incident_values)), repeat=2):
            start[u, w] = [0.5, 0.5] if zone in (u, w) else [1.0, 0.0]
        initial.append(Table((Parent.state("incident1"), Parent.state("incident2")), start, part.name))
    observations = []
    for i, reading in enumerate(readings):
        table = np.zeros((n_a, components, 2, 3))
        for a, p, v in itertools.product(range(n_a), range(components), range(2)):
            if REPAIR_ACTIONS[a] == "test" and p == i:
                table[a, p, v] = [0.0, 0.85, 0.15] if v == 0 else [0.0, 0.15, 0.85]
            else:
                table[a, p, v, 0] = 1.0
        observations.append(Table((ACTION_PARENT, Parent.next("tech"), Parent.next(parts[i].name)), table, reading.name))
    for z, alarm in enumerate(alarms):
        members = list(range(z * zone_size, (z + 1) * zone_size))
        table = np.zeros((n_a, components, *([2] * zone_size), 3))
        for a, p in itertools.product(range(n_a), range(components)):
            for faults in itertools.product(range(2), repeat=zone_size):
                if REPAIR_ACTIONS[a] == "listen" and p in members:
                    sounds = 0.9 if any(faults) else 0.1
                    table[(a, p, *faults)] = [0.0, 1.0 - sounds, sounds]
                else:
                    table[(a, p, *faults, 0)] = 1.0
        observations.append(Table((ACTION_PARENT, Parent.next("tech"), *(Parent.next(parts[m].name) for m in members)),
                                  table, alarm.name))
    rewards = [Table((Parent.state(part.name),), np.array([0.0, -1.0])) for part in parts]
    rewards.append(Table((ACTION_PARENT,), np.array([-1.0 if a == "repair" else 0.0 for a in REPAIR_ACTIONS])))
    variables = (tech, *incidents, *parts)
    order = {v.name: k for k, v in enumerate(variables)}
    obs_variables = (*readings, *alarms)
    obs_order = {v.name: k for k, v in enumerate(obs_variables)}
    return FactoredPomdp(
        discount=discount, actions=REPAIR_ACTIONS, state_variables=variables, observation_variables=obs_variables,
        initial=tuple(sorted(initial, key=lambda t: order[t.child or ""])),
        transitions=tuple(sorted(transitions, key=lambda t: order[t.child or ""])),
        observations=tuple(sorted(observations, key=lambda t: obs_order[t.child or ""])), rewards=tuple(rewards),
        notes=(f"network repair: {components} components in zones of {zone_size}",))


def large_model() -> FactoredPomdp:
    """The benchmark's model of at least 10^7 states."""
    return network_repair()
