"""SARSOP's ``.policy`` files: alpha vectors with an action and an observed-state index.

The format (written by SARSOP's ``AlphaPlanePoolSet::write``, read by
``AlphaVectorPolicy::readFromFile``)::

    <?xml version="1.0" encoding="ISO-8859-1"?>
    <Policy version="0.1" type="value" model="Tiger.pomdp" xmlns:xsi="..." xsi:noNamespaceSchemaLocation="policyx.xsd">
    <AlphaVector vectorLength="2" numObsValue="1" numVectors="3">
    <Vector action="0" obsValue="0">19.3711 19.3711 </Vector>
    ...
    </AlphaVector> </Policy>

``vectorLength`` counts the hidden states (mixed radix over the hidden state variables in
declaration order, the last varying fastest); ``numObsValue`` the combinations of the
fully observable variables, ``obsValue`` being their mixed-radix index in the same way;
``action`` is a 0-based index.  Vectors are written dense, one per line, numbers in
shortest round-trip form (SARSOP reads them with ``atof``); the reader also takes
``<SparseVector>`` with ``<Entry>index value</Entry>`` children.
"""

from __future__ import annotations

import xml.parsers.expat
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, TextIO
from xml.sax.saxutils import quoteattr

import numpy as np

from ..errors import FormatError
from .cassandra import format_numbers
from .files import read_text

if TYPE_CHECKING:
    from ..model.access import PlanningModel
    from ..solve.bounds import Rows
    from ..solve.policy import AlphaVectorPolicy

_HEADER = ('<Policy version="0.1" type="value" model={model} '
           'xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="policyx.xsd">')


def check_policy_writable(model: PlanningModel) -> None:
    """Refuse, before any solving, a model whose policies SARSOP's format cannot hold."""
    if model.restricted:
        combinations = float(np.prod([len(v.values) for v in model.source_hidden_variables()], dtype=np.float64))
        raise FormatError(
            "SARSOP's policy format needs vectors over every combination of the hidden variables, "
            f"{combinations:.3g} here",
            notes=[f"pbcp-dd solves this model on the {model.n_hidden:,} hidden states reachable from b0; "
                   "leave out -o to get the certified bounds, or use the policy from Python "
                   "(pbcp_dd.solve.solve, then pbcp_dd.solve.simulate on solution.policy)"])


def write_policy(policy: AlphaVectorPolicy, out: TextIO, *, model_name: str = "",
                 canonical: AlphaVectorPolicy | None = None) -> None:
    """Write `policy` in SARSOP's format (hidden states in declaration order).

    `canonical`, a policy over canonical beliefs that `policy` expands, is written first,
    its vectors marked ``form="canonical"`` and its symmetries recorded in the attribute
    ``symmetries`` of ``<AlphaVector>`` (SARSOP's reader skips attributes it does not know
    and uses every vector; :func:`read_policy_text` uses the marked ones)."""
    model = policy.model
    order = model.declaration_order()
    check_policy_writable(model)
    kept: set[tuple[int, int, bytes]] = set()
    marked = ""
    if canonical is not None:
        assert canonical.canonical is not None
        for x in canonical.vectors:
            kept.update((x, int(a), np.asarray(v).tobytes()) for v, a in zip(canonical.rows(x), canonical.actions[x],
                                                                            strict=True))
        marked = f" symmetries={quoteattr(canonical.canonical.signature())}"
    rest = [(x, vector, int(action)) for x in sorted(policy.vectors)
            for vector, action in zip(policy.rows(x), policy.actions[x], strict=True)
            if (x, int(action), np.asarray(vector).tobytes()) not in kept]
    count = len(rest) + (canonical.size if canonical is not None else 0)
    out.write('<?xml version="1.0" encoding="ISO-8859-1"?>\n')
    out.write(_HEADER.format(model=quoteattr(model_name or "pbcp-dd")) + "\n")
    out.write(f'<AlphaVector vectorLength="{model.n_hidden}" numObsValue="{model.n_observed}" '
              f'numVectors="{count}"{marked}>\n')
    if canonical is not None:
        for x in sorted(canonical.vectors):
            for vector, action in zip(canonical.rows(x), canonical.actions[x], strict=True):
                out.write(f'<Vector action="{int(action)}" obsValue="{x}" form="canonical">'
                          f'{format_numbers(np.asarray(vector)[order])} </Vector>\n')
    for x, vector, action in rest:
        out.write(f'<Vector action="{action}" obsValue="{x}">{format_numbers(np.asarray(vector)[order])} </Vector>\n')
    out.write("</AlphaVector> </Policy>\n")


def save_policy(policy: AlphaVectorPolicy, path: str | Path, *, model_name: str = "",
                canonical: AlphaVectorPolicy | None = None) -> None:
    try:
        with open(path, "w", encoding="ISO-8859-1") as out:
            write_policy(policy, out, model_name=model_name, canonical=canonical)
    except OSError as error:
        raise FormatError(f"cannot write {str(path)!r}: {error.strerror or error}") from None


@dataclass
class _Element:
    """An XML element with the position of its start tag (line and column from 1)."""

    tag: str
    attributes: dict[str, str]
    line: int
    column: int
    text: list[str] = field(default_factory=list)
    children: list[_Element] = field(default_factory=list)

    def where(self, path: str) -> str:
        return f"{path}:{self.line}:{self.column}"

    def find(self, tag: str) -> _Element | None:
        return next((child for child in self.children if child.tag == tag), None)


def _parse(text: str, path: str) -> _Element:
    """The element tree of `text`, with positions (expat directly: ElementTree keeps none)."""
    parser = xml.parsers.expat.ParserCreate()
    stack: list[_Element] = []
    roots: list[_Element] = []

    def start(tag: str, attributes: dict[str, str]) -> None:
        element = _Element(tag, attributes, parser.CurrentLineNumber, parser.CurrentColumnNumber + 1)
        (stack[-1].children if stack else roots).append(element)
        stack.append(element)

    def end(tag: str) -> None:
        stack.pop()

    def data(chunk: str) -> None:
        if stack:
            stack[-1].text.append(chunk)

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = data
    try:
        parser.Parse(text, True)
    except xml.parsers.expat.ExpatError as error:
        raise FormatError(f"{path}:{error.lineno}:{error.offset + 1}: not a well-formed policy file (is it truncated?)",
                          notes=["SARSOP's policy files are XML with <Policy> and <AlphaVector>"]) from None
    return roots[0]


def read_policy_text(text: str, model: PlanningModel, path: str = "<policy>") -> AlphaVectorPolicy:
    """Parse a SARSOP policy for `model`; errors name the line and column of the element.

    A file that marks canonical vectors (:func:`write_policy`) for the symmetries `model`
    has is read as that canonical policy, and the numbers of its other vectors (the
    expansion for SARSOP's tools) are not read: half the time on 10i10p10r's 16,000."""
    from ..solve.policy import AlphaVectorPolicy

    root = _parse(text, path)
    if root.tag != "Policy":
        raise FormatError(f"{root.where(path)}: the root element is <{root.tag}>, not <Policy>",
                          notes=["this is not a SARSOP policy file"])
    block = root.find("AlphaVector")
    if block is None:
        raise FormatError(f"{root.where(path)}: no <AlphaVector> element in <Policy>")
    length = _attribute(block, "vectorLength", path)
    observed = _attribute(block, "numObsValue", path)
    if length != model.n_hidden or observed != model.n_observed:
        raise FormatError(
            f"{block.where(path)}: the policy is for a model with {length} hidden state(s) and {observed} observed "
            f"value(s), this model has {model.n_hidden} and {model.n_observed}",
            notes=["a policy belongs to the model it was computed for (same variables, same fully observable ones)"])
    order = model.declaration_order()
    headers: list[tuple[_Element, int, int, bool]] = []
    for element in block.children:
        where = element.where(path)
        if element.tag not in ("Vector", "SparseVector"):
            raise FormatError(f"{where}: unexpected <{element.tag}> in <AlphaVector>")
        action = _attribute(element, "action", path)
        x = _attribute(element, "obsValue", path)
        if not 0 <= action < len(model.actions):
            raise FormatError(f"{where}: a vector has action {action}, the model has {len(model.actions)} actions")
        if not 0 <= x < model.n_observed:
            raise FormatError(f"{where}: a vector has obsValue {x}, the model has {model.n_observed} observed values")
        form = element.attributes.get("form")
        if form is not None and form != "canonical":
            raise FormatError(f"{where}: a vector has form={form!r}; pbcp-dd writes only form=\"canonical\"")
        headers.append((element, action, x, form == "canonical"))
    if not headers:
        raise FormatError(f"{block.where(path)}: the policy has no vectors")
    notes: tuple[str, ...] = ()
    symmetries = None
    if any(marked for *_, marked in headers):
        from ..solve.bounds import Canonical

        symmetries = Canonical(model)
        recorded = block.attributes.get("symmetries")
        if recorded is None or recorded != symmetries.signature() or not symmetries.active:
            symmetries = None
            notes = (f"{path}: the policy's canonical vectors are for other interchangeable values than this model "
                     "has; all of its vectors are used as they are, which may act worse than the policy as solved",)
    # the policy as solved, where the file marks it: it keeps its lower bound everywhere (the
    # expansion beside it, for SARSOP's tools, only at the beliefs it was made for); only the
    # vectors used are read
    vectors: dict[int, list[np.ndarray]] = {}
    actions: dict[int, list[int]] = {}
    for element, action, x, marked in headers:
        if symmetries is not None and not marked:
            continue
        vector = np.zeros(length)
        vector[order] = _numbers(element, length, path)
        vectors.setdefault(x, []).append(vector)
        actions.setdefault(x, []).append(action)
    return AlphaVectorPolicy(model, {x: _rows(v, length) for x, v in vectors.items()},
                             {x: np.array(a, dtype=np.int64) for x, a in actions.items()}, symmetries, notes)


def _numbers(element: _Element, length: int, path: str) -> np.ndarray:
    """The entries of a <Vector> or <SparseVector>, in the file's order."""
    where = element.where(path)
    declared = np.zeros(length)
    if element.tag == "Vector":
        try:
            numbers = [float(t) for t in "".join(element.text).split()]
        except ValueError:
            raise FormatError(f"{where}: a <Vector> holds something that is not a number") from None
        if len(numbers) != length:
            raise FormatError(f"{where}: a <Vector> has {len(numbers)} numbers, expected {length}")
        declared[:] = numbers
    else:
        for entry in element.children:
            parts = "".join(entry.text).split()
            try:
                if entry.tag != "Entry" or len(parts) != 2:
                    raise ValueError
                index, value = int(parts[0]), float(parts[1])
            except ValueError:
                raise FormatError(f"{entry.where(path)}: an <Entry> is not 'index value'") from None
            if not 0 <= index < length:
                raise FormatError(f"{entry.where(path)}: an <Entry> index {index} is out of range (0 to {length - 1})")
            declared[index] = value
    if not np.all(np.isfinite(declared)):
        raise FormatError(f"{where}: a vector has a value that is not finite")
    return declared


def _rows(vectors: list[np.ndarray], length: int) -> np.ndarray | Rows:
    from ..solve.bounds import Rows

    if len(vectors) * length < 1 << 19:
        return np.stack(vectors)
    rows = Rows(length)
    for vector in vectors:
        rows.append(vector)
    return rows


def load_policy(path: str | Path, model: PlanningModel) -> AlphaVectorPolicy:
    text = read_text(path, "ISO-8859-1")
    return read_policy_text(text, model, str(path))


def _attribute(element: _Element, name: str, path: str) -> int:
    value = element.attributes.get(name)
    if value is None:
        raise FormatError(f"{element.where(path)}: <{element.tag}> has no attribute {name}")
    try:
        return int(value)
    except ValueError:
        raise FormatError(f"{element.where(path)}: the attribute {name} of <{element.tag}> is {value!r}, "
                          "not an integer") from None
