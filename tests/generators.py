"""Hypothesis strategies for random action descriptions in the prototype's LPMLN style.

A generated description has multi-valued inertial fluents (2-4 values), Boolean actions (at
most one at a time, doing nothing allowed or not), pf constants with random rational
distributions, action effects that depend on pf constants and on the state, a statically
determined fluent (possibly defined through a positive loop or an aggregate), observation
constants (NA by default) with noisy sensing laws, utility laws over the state, the next
state, pf constants and auxiliary atoms, soft rules that are not probability facts, and
sometimes a D_init with initpf constants.  Most satisfy the paper's assumptions; the ones
that do not must be rejected in the same way by every method.
"""

from __future__ import annotations

from fractions import Fraction

from hypothesis import strategies as st


def _distribution(draw: st.DrawFn, size: int) -> list[Fraction]:
    weights = [draw(st.integers(1, 5)) for _ in range(size)]
    total = sum(weights)
    return [Fraction(w, total) for w in weights]


@st.composite
def action_descriptions(draw: st.DrawFn, *, max_fluents: int = 3, max_actions: int = 3) -> str:
    """LPMLN text of a random action description."""
    lines: list[str] = ["step(0..m). astep(0..m-1). boolean(t; f)."]
    n_fluents = draw(st.integers(1, max_fluents))
    domains = [[f"v{k}" for k in range(draw(st.integers(2, 4)))] for _ in range(n_fluents)]
    fluents = [f"X{i}" for i in range(n_fluents)]
    for name, domain in zip(fluents, domains, strict=True):
        lines.append(f"dom_{name}({'; '.join(domain)}).")
        lines.append(f":- fl_{name}(V1, I), fl_{name}(V2, I), V1 != V2.")
        lines.append(f":- not fl_{name}(V, I) : dom_{name}(V); step(I).")
        lines.append(f"{{fl_{name}(V, 0)}} :- dom_{name}(V).")
        lines.append(f"{{fl_{name}(V, I+1)}} :- fl_{name}(V, I), astep(I).")

    n_pfs = draw(st.integers(0, 2))
    pfs: list[tuple[str, list[str]]] = []
    for j in range(n_pfs):
        values = [f"w{k}" for k in range(draw(st.integers(2, 3)))]
        name = f"P{j}"
        pfs.append((name, values))
        lines.append(f":- pf_{name}(V1, I), pf_{name}(V2, I), V1 != V2.")
        lines.append(f":- {', '.join(f'not pf_{name}({v}, I)' for v in values)}, astep(I).")
        for value, p in zip(values, _distribution(draw, len(values)), strict=True):
            lines.append(f"@log({p.numerator}/{p.denominator}) pf_{name}({value}, I) :- astep(I).")

    n_actions = draw(st.integers(1, max_actions))
    actions = [f"A{k}" for k in range(n_actions)]
    for action in actions:
        lines.append(f"{{act_{action}(B, I)}} :- boolean(B), astep(I).")
        lines.append(f":- act_{action}(t, I), act_{action}(f, I).")
        lines.append(f":- not act_{action}(t, I), not act_{action}(f, I), astep(I).")
    chosen = "; ".join(f"act_{a}(t, I)" for a in actions)
    if draw(st.booleans()):
        lines.append(f":- 2 {{ {chosen} }}, astep(I).")  # doing nothing is allowed
    else:
        lines.append(f":- not 1 {{ {chosen} }} 1, astep(I).")

    # effects: each (action, fluent) pair is inertial, set by a pf constant, or a function of the state
    for action in actions:
        for index, (name, domain) in enumerate(zip(fluents, domains, strict=True)):
            kind = draw(st.sampled_from(["inertial", "pf", "state", "constant"] if pfs else ["inertial", "state", "constant"]))
            if kind == "pf":
                pf_name, pf_values = draw(st.sampled_from(pfs))
                for value in pf_values:
                    target = draw(st.sampled_from(domain))
                    lines.append(f"fl_{name}({target}, I+1) :- act_{action}(t, I), pf_{pf_name}({value}, I).")
            elif kind == "state":
                source = draw(st.integers(0, n_fluents - 1))
                for value in domains[source]:
                    target = draw(st.sampled_from(domain))
                    lines.append(f"fl_{name}({target}, I+1) :- act_{action}(t, I), fl_{fluents[source]}({value}, I).")
            elif kind == "constant":
                lines.append(f"fl_{name}({draw(st.sampled_from(domain))}, I+1) :- act_{action}(t, I).")
            del index

    # a statically determined Boolean fluent: defined directly, through a positive loop, or an aggregate
    if draw(st.booleans()):
        definition = draw(st.sampled_from(["direct", "loop", "aggregate"]))
        first = fluents[0]
        if definition == "direct":
            lines.append(f"fl_S(t, I) :- fl_{first}(v0, I).")
        elif definition == "loop":
            lines.append(f"loop_p(I) :- loop_q(I). loop_q(I) :- loop_p(I). loop_p(I) :- fl_{first}(v0, I).")
            lines.append("fl_S(t, I) :- loop_q(I).")
        else:
            lines.append(f"fl_S(t, I) :- step(I), #count {{ V : fl_X{draw(st.integers(0, n_fluents - 1))}(V, I), V != v0 }} >= 1.")
        lines.append("fl_S(f, I) :- step(I), not fl_S(t, I).")

    # observations: a sensing action reports a fluent, noisily if there is a pf constant
    n_observations = draw(st.integers(0, 2))
    for k in range(n_observations):
        name = f"O{k}"
        source = draw(st.integers(0, n_fluents - 1))
        domain = domains[source]
        lines.append(f"dom_{name}(na; {'; '.join(domain)}).")
        lines.append(f":- obs_{name}(V1, I), obs_{name}(V2, I), V1 != V2.")
        lines.append(f":- not obs_{name}(V, I) : dom_{name}(V); step(I).")
        lines.append(f"{{obs_{name}(V, 0)}} :- dom_{name}(V), V != na.")
        lines.append(f"{{obs_{name}(na, I)}} :- step(I).")
        sensor = draw(st.sampled_from(actions))
        if pfs and draw(st.booleans()):
            pf_name, pf_values = draw(st.sampled_from(pfs))
            good = pf_values[0]
            lines.append(f"obs_{name}(V, I+1) :- fl_X{source}(V, I+1), act_{sensor}(t, I), pf_{pf_name}({good}, I).")
            noise = draw(st.sampled_from(domain))
            lines.append(f"obs_{name}({noise}, I+1) :- act_{sensor}(t, I), not pf_{pf_name}({good}, I), astep(I).")
        else:
            lines.append(f"obs_{name}(V, I+1) :- fl_X{source}(V, I+1), act_{sensor}(t, I).")

    # utility laws: over the action and state, the next state, pf constants, auxiliary atoms
    for k in range(draw(st.integers(1, 4))):
        value = draw(st.integers(-20, 20))
        action = draw(st.sampled_from(actions))
        shape = draw(st.sampled_from(["action", "state", "next", "pf", "soft"] if pfs else ["action", "state", "next", "soft"]))
        if shape == "action":
            lines.append(f"utility({value}, I+1, u{k}) :- act_{action}(t, I).")
        elif shape == "state":
            source = draw(st.integers(0, n_fluents - 1))
            lines.append(f"utility({value}, I+1, u{k}, V) :- act_{action}(t, I), fl_X{source}(V, I), V != v1.")
        elif shape == "next":
            source = draw(st.integers(0, n_fluents - 1))
            lines.append(f"utility({value}, I+1, u{k}) :- act_{action}(t, I), fl_X{source}(v0, I+1).")
        elif shape == "pf":
            pf_name, pf_values = draw(st.sampled_from(pfs))
            lines.append(f"utility({value}, I+1, u{k}) :- act_{action}(t, I), pf_{pf_name}({pf_values[-1]}, I).")
        else:
            # a soft rule that is not a probability fact decides an auxiliary atom the reward reads
            weight = draw(st.sampled_from(["0.5", "-1.25", "@log(1/3)", "2"]))
            lines.append(f"{weight} bonus{k}(I) :- act_{action}(t, I).")
            lines.append(f"utility({value}, I+1, u{k}) :- bonus{k}(I).")

    # D_init: sometimes initpf constants pick the initial value of the first fluent
    if draw(st.booleans()):
        first, domain = fluents[0], domains[0]
        lines.append("#program init.")
        lines.append(":- initpf_Init(V1, 0), initpf_Init(V2, 0), V1 != V2.")
        lines.append(f":- not initpf_Init(V, 0) : dom_{first}(V).")
        for value, p in zip(domain, _distribution(draw, len(domain)), strict=True):
            lines.append(f"@log({p.numerator}/{p.denominator}) initpf_Init({value}, 0).")
        lines.append(f":- initpf_Init(V, 0), not fl_{first}(V, 0).")
        for other, other_domain in zip(fluents[1:], domains[1:], strict=True):
            lines.append(f":- not fl_{other}({draw(st.sampled_from(other_domain))}, 0).")
    return "\n".join(lines) + "\n"
