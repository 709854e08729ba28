"""pbcp-dd: pBC+ action descriptions compiled into POMDPs with decision diagrams.

Glossary (the vocabulary of Wang, Zhang and Lee, *Bridging Commonsense Reasoning and
Probabilistic Planning via a Probabilistic Action Language*, TPLP 2019):

fluent
    A constant describing the state (``ItemReq``); regular fluents change by dynamic laws,
    statically determined ones are defined by static laws, rigid ones never change.
action
    A Boolean constant the agent controls; at most one is true at a time (Assumption 1).
    The assignment with no action true is the action ``none``.
pf constant
    A probabilistic fact constant whose value is chosen at random at every step; all
    nondeterminism of a transition comes from pf constants (Assumption 2).
initpf constant
    Like a pf constant, but chosen once, in D_init, to pick the initial state (Assumption 3).
observation constant
    A constant the agent perceives after a transition; its value is NA unless an
    observation dynamic law says otherwise.
utility law
    ``reward v if F after G``: the transition earns v when it satisfies F and G.
D_m, D0, D1
    The LPMLN translation of the action description for histories of length m; D0 defines
    the states and observations, D1 the transitions, observation and reward functions.
D_init
    Initial static laws and initpf declarations: the initial belief b0.
transition, belief
    A triple (s, a, s') of Definition 1 with probability T(s, a, s'); a belief is a
    probability distribution over states.

Stages (one subpackage each): ``lang`` (front ends) → ``ground`` (clingo) → ``diagrams``
(BDDs, ADDs) → ``model`` (flat and factored POMDPs) → ``compile`` (enumerate, compositional,
symbolic) → ``io`` (writers, readers) → ``cli``.
"""

__version__ = "0.1.0"

_STAGES = frozenset({"cli", "compile", "diagrams", "ground", "interop", "io", "lang", "model", "solve"})


def __getattr__(name: str) -> object:
    """The stages load when first used (``import pbcp_dd; pbcp_dd.solve.solve(...)``): the
    package itself imports nothing heavy (clingo, dd, scipy)."""
    if name in _STAGES:
        import importlib

        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
