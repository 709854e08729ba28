"""The canonical S, A and Ω of Definition 1, shared by every compiler.

States and observations are tuples of value indices, one per fluent (observation)
constant in the constants' canonical order, and are sorted; so every method lists them in
the same order whatever order the solver finds the models in.  Actions are `None` (no
action is true, named ``none``) followed by the action constants in canonical order.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

from clingo.symbol import Function, Symbol

from ..errors import InputError
from ..ground.signature import FALSE, Constant, Kind, Signature
from ..model.flat import Assignment

NO_ACTION_NAME = "none"
NA = Function("na")

ValueTuple = tuple[int, ...]
Action = Constant | None


def domains_of(signature: Signature, kind: Kind) -> tuple[tuple[Constant, ...], tuple[tuple[Symbol, ...], ...]]:
    """The constants of a kind in canonical order, with their sorted domains."""
    constants = signature.of_kind(kind)
    return constants, tuple(signature.domains[c] for c in constants)


@dataclass(frozen=True)
class Vocabulary:
    """S, A and Ω with their names; built once from D0 and D1."""

    fluents: tuple[Constant, ...]
    fluent_domains: tuple[tuple[Symbol, ...], ...]
    observation_constants: tuple[Constant, ...]
    observation_domains: tuple[tuple[Symbol, ...], ...]
    states: tuple[ValueTuple, ...]
    observations: tuple[ValueTuple, ...]
    actions: tuple[Action, ...]
    state_index: Mapping[ValueTuple, int] = field(repr=False, compare=False, default_factory=dict)
    observation_index: Mapping[ValueTuple, int] = field(repr=False, compare=False, default_factory=dict)
    action_index: Mapping[Action, int] = field(repr=False, compare=False, default_factory=dict)

    @staticmethod
    def build(
        fluents: Sequence[Constant],
        fluent_domains: Sequence[Sequence[Symbol]],
        observation_constants: Sequence[Constant],
        observation_domains: Sequence[Sequence[Symbol]],
        states: Iterable[ValueTuple],
        observations: Iterable[ValueTuple],
        actions: Iterable[Action],
    ) -> Vocabulary:
        state_list = tuple(sorted(set(states)))
        observation_list = tuple(sorted(set(observations)))
        action_list = sort_actions(actions)
        return Vocabulary(
            tuple(fluents), tuple(tuple(d) for d in fluent_domains),
            tuple(observation_constants), tuple(tuple(d) for d in observation_domains),
            state_list, observation_list, action_list,
            {s: i for i, s in enumerate(state_list)},
            {o: i for i, o in enumerate(observation_list)},
            {a: i for i, a in enumerate(action_list)},
        )

    def state_assignment(self, index: int) -> Assignment:
        return _assignment(self.fluents, self.fluent_domains, self.states[index])

    def observation_assignment(self, index: int) -> Assignment:
        return _assignment(self.observation_constants, self.observation_domains, self.observations[index])

    def action_names(self) -> tuple[str, ...]:
        return tuple(action_name(a) for a in self.actions)

    def all_na_observation(self) -> ValueTuple | None:
        """The observation in which every observation constant is NA (false if Boolean)."""
        values = []
        for constant, domain in zip(self.observation_constants, self.observation_domains, strict=True):
            target = FALSE if constant.by_presence else NA
            if target not in domain:
                return None
            values.append(domain.index(target))
        return tuple(values)

    def describe_state(self, state: ValueTuple) -> str:
        return ", ".join(f"{c}={d[v]}" for c, d, v in zip(self.fluents, self.fluent_domains, state, strict=True)) or "(no fluents)"

    def describe_observation(self, observation: ValueTuple) -> str:
        return ", ".join(
            f"{c}={d[v]}" for c, d, v in zip(self.observation_constants, self.observation_domains, observation, strict=True)
        ) or "(no observation constants)"


def _assignment(constants: Sequence[Constant], domains: Sequence[Sequence[Symbol]], values: ValueTuple) -> Assignment:
    return tuple((str(c), str(d[v])) for c, d, v in zip(constants, domains, values, strict=True))


def action_name(action: Action) -> str:
    """``none`` for the empty action assignment, else the action constant (``Open(left)``)."""
    return NO_ACTION_NAME if action is None else str(action)


def sort_actions(actions: Iterable[Action]) -> tuple[Action, ...]:
    """`none` first, then action constants in canonical order."""
    distinct = set(actions)
    named = sorted((a for a in distinct if a is not None), key=lambda c: c.sort_key)
    result: list[Action] = [None] if None in distinct else []
    result.extend(named)
    for constant in named:
        if str(constant) == NO_ACTION_NAME and None in distinct:
            raise InputError(
                "an action constant is called `none`, the name of the no-action assignment",
                notes=["rename the action (for instance to `noop`); `none` names the assignment with no action"],
            )
    return tuple(result)
