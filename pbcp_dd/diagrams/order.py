"""The BDD variable order: blocks of atoms, one block per constant and step.

Top to bottom, the *anchors*: the action atoms (each action's `t` and `f` atoms together),
then for every fluent its step-0 and step-1 atoms side by side.  Every pf constant,
observation constant and initpf constant comes right after the last anchor it shares a rule
with (pf constants before the observations they decide); every other atom (auxiliary atoms,
`__pbcp_unsat` atoms, utility atoms that stay in the diagram, clingo's own atoms) right
after the last block it shares a rule with.

Blocks of one constant are contiguous, so that a multi-valued variable of the numeric
diagrams corresponds to a run of BDD levels.  Summed atoms (pf, observations, auxiliaries)
below the kept ones make the weighted counts cheap; the diagrams stay small because each
block sits next to the blocks its rules connect it with.
"""

from __future__ import annotations

import enum
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from ..ground.program import Atom, GroundProgram, GroundWeightRule
from ..ground.signature import Constant, Kind, Signature


class BlockKind(enum.Enum):
    """What a run of atoms holds: the actions, the values of one constant at one step (of
    the constant's kind), or one auxiliary atom."""

    ACTIONS = "actions"
    CONSTANT = "constant"
    AUXILIARY = "auxiliary"


@dataclass(frozen=True)
class Block:
    """A run of atoms: all values of one constant at one step, the actions, or one auxiliary."""

    kind: BlockKind
    constant: Constant | None
    step: int
    atoms: tuple[Atom, ...]

    def holds(self, *kinds: Kind) -> bool:
        """Whether the block holds a constant of one of `kinds`."""
        return self.constant is not None and self.constant.kind in kinds

    @property
    def label(self) -> str:
        if self.kind is BlockKind.ACTIONS:
            return "actions"
        if self.constant is None:
            return f"aux({len(self.atoms)})"
        return f"{self.step}:{self.constant}"


@dataclass(frozen=True)
class VariableOrder:
    """Blocks in order; `atoms` lists every atom that gets a BDD variable, top first."""

    blocks: tuple[Block, ...]

    @property
    def atoms(self) -> tuple[Atom, ...]:
        return tuple(a for block in self.blocks for a in block.atoms)

    def describe(self, limit: int = 12, bits: Mapping[Atom, int] | None = None) -> str:
        """A one-line summary: ``actions(36) aux(1) 0:Pos(320 in 9 bits) ...``; `bits` gives
        the width of the atoms of logarithmically encoded blocks."""
        bits = bits or {}
        parts = []
        aux = 0
        for block in self.blocks:
            if block.kind is BlockKind.AUXILIARY:
                aux += len(block.atoms)
                continue
            if aux:
                parts.append(f"aux({aux})")
                aux = 0
            width = next((bits[a] for a in block.atoms if a in bits), None)
            parts.append(f"{block.label}({len(block.atoms)}{'' if width is None else f' in {width} bits'})")
        if aux:
            parts.append(f"aux({aux})")
        shown = parts if len(parts) <= limit else [*parts[: limit - 1], f"... {len(parts) - limit + 1} more"]
        return " ".join(shown)


def constant_blocks(signature: Signature, kind: Kind, step: int, present: set[Atom]) -> list[Block]:
    """One block per constant of `kind` at `step`, its atoms in value order."""
    blocks = []
    for constant in signature.of_kind(kind):
        atoms = signature.constant_atoms(constant, step)
        ordered = tuple(atoms[v] for v in sorted(atoms) if atoms[v] in present)
        if ordered:
            blocks.append(Block(BlockKind.CONSTANT, constant, step, ordered))
    return blocks


def action_block(signature: Signature, present: set[Atom]) -> Block | None:
    """The step-0 action atoms: for each action constant its `t` (or presence) then `f` atom.

    Action constants come grouped by name, the names with the most constants first: after
    an action is chosen the BDD checks that all later ones are false, a chain per distinct
    effect, and the large groups (Deliver(i, p, r)) usually share one effect.
    """
    atoms: list[Atom] = []
    constants = signature.of_kind(Kind.ACTION)
    group_size: dict[str, int] = defaultdict(int)
    for constant in constants:
        group_size[constant.name] += 1
    for constant in sorted(constants, key=lambda c: (-group_size[c.name], c.sort_key)):
        atoms.extend(a for a in signature.action_atoms(constant) if a is not None and a in present)
    return Block(BlockKind.ACTIONS, None, 0, tuple(atoms)) if atoms else None


def choose_order(program: GroundProgram, signature: Signature, variables: Iterable[Atom]) -> VariableOrder:
    """The order described in the module docstring, for the atoms in `variables`."""
    present = set(variables)
    horizon = program.horizon
    anchors: list[Block] = []
    actions = action_block(signature, present)
    if actions is not None:
        anchors.append(actions)
    for constant in signature.of_kind(Kind.FLUENT):
        for step in range(horizon + 1):
            atoms = signature.constant_atoms(constant, step)
            ordered = tuple(atoms[v] for v in sorted(atoms) if atoms[v] in present)
            if ordered:
                anchors.append(Block(BlockKind.CONSTANT, constant, step, ordered))
    others: list[Block] = []
    others.extend(constant_blocks(signature, Kind.PF, 0, present))
    if horizon >= 1:
        others.extend(constant_blocks(signature, Kind.OBSERVATION, horizon, present))
    others.extend(constant_blocks(signature, Kind.INITPF, 0, present))
    others.extend(constant_blocks(signature, Kind.OBSERVATION, 0, present))
    blocks = _attach(anchors, others, program)
    placed = {a for block in blocks for a in block.atoms}
    remaining = sorted(present - placed)
    return VariableOrder(tuple(_place_auxiliaries(blocks, remaining, program)))


def _rule_atom_lists(program: GroundProgram) -> Iterable[list[Atom]]:
    for rule in program.all_rules():
        if isinstance(rule, GroundWeightRule):
            yield [*rule.head, *(abs(literal) for literal, _ in rule.body)]
        else:
            yield [*rule.head, *(abs(literal) for literal in rule.body)]


def _attach(anchors: list[Block], others: list[Block], program: GroundProgram) -> list[Block]:
    """Place each non-anchor block right after the last anchor it shares a rule with.

    Rules are followed through one auxiliary atom (clingo's atoms for conditional literals
    and aggregates sit between a constant and the atoms it depends on).  Blocks without
    an anchor go to the end; blocks after the same anchor keep the order of `others`.
    """
    anchor_of = {a: i for i, block in enumerate(anchors) for a in block.atoms}
    other_of = {a: j for j, block in enumerate(others) for a in block.atoms}
    best = [-1] * len(others)
    via_aux: dict[Atom, set[int]] = defaultdict(set)  # auxiliary atom -> anchors it touches
    aux_others: dict[Atom, set[int]] = defaultdict(set)
    for atoms in _rule_atom_lists(program):
        anchor_indices = {anchor_of[a] for a in atoms if a in anchor_of}
        other_indices = {other_of[a] for a in atoms if a in other_of}
        top = max(anchor_indices, default=-1)
        for j in other_indices:
            best[j] = max(best[j], top)
        for a in atoms:
            if a not in anchor_of and a not in other_of:
                via_aux[a] |= anchor_indices
                aux_others[a] |= other_indices
    for aux, indices in aux_others.items():
        top = max(via_aux[aux], default=-1)
        for j in indices:
            best[j] = max(best[j], top)
    after: dict[int, list[Block]] = defaultdict(list)
    for j, block in enumerate(others):
        after[best[j]].append(block)
    ordered: list[Block] = list(after.get(-1, [])) if not anchors else []
    for i, block in enumerate(anchors):
        ordered.append(block)
        ordered.extend(after.get(i, []))
    if anchors:
        ordered.extend(after.get(-1, []))
    return ordered


def _place_auxiliaries(blocks: list[Block], remaining: Sequence[Atom], program: GroundProgram) -> list[Block]:
    """Insert every remaining atom after the last block it shares a rule with."""
    block_of: dict[Atom, int] = {a: i for i, block in enumerate(blocks) for a in block.atoms}
    neighbours: dict[Atom, set[Atom]] = defaultdict(set)
    wanted = set(remaining)
    for atoms in _rule_atom_lists(program):
        members = [a for a in atoms if a in wanted]
        if not members:
            continue
        for member in members:
            neighbours[member].update(atoms)
    after: dict[int, list[Atom]] = defaultdict(list)
    pending = list(remaining)
    position: dict[Atom, float] = {}
    # auxiliaries that depend on auxiliaries: a few rounds of propagation suffice in practice
    for _ in range(4):
        unresolved = []
        for atom in pending:
            anchors = [block_of[n] for n in neighbours[atom] if n in block_of]
            anchors += [position[n] for n in neighbours[atom] if n in position]  # type: ignore[misc]
            if anchors or _ == 3:
                position[atom] = max(anchors, default=len(blocks) - 1)
            else:
                unresolved.append(atom)
        pending = unresolved
        if not pending:
            break
    for atom in remaining:
        after[int(position.get(atom, len(blocks) - 1))].append(atom)
    ordered: list[Block] = []
    for i, block in enumerate(blocks):
        ordered.append(block)
        for atom in after.get(i, []):
            ordered.append(Block(BlockKind.AUXILIARY, None, 0, (atom,)))
    for atom in after.get(-1, []):
        ordered.insert(0, Block(BlockKind.AUXILIARY, None, 0, (atom,)))
    if not blocks:
        ordered = [Block(BlockKind.AUXILIARY, None, 0, (a,)) for a in remaining]
    return ordered
