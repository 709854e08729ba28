"""Cassandra's `.pomdp` format: writer and reader.

The writer emits named states, actions and observations, sparse `T:`/`O:`/`R:` entries with
probabilities printed in full (shortest round-trip) precision, and `values: reward` (SARSOP
ignores `values: cost` and would maximize costs).  Comments starting with ``# pbcp-dd:``
carry each state's and observation's assignment as JSON, so that reading a file pbcp-dd
wrote gives back the same model.

The reader accepts the whole format: counts or names, `start:` as a vector, `uniform`, a
state, `include:` or `exclude:` lists; `T`, `O` and `R` entries with `*` wildcards, rows,
matrices, `uniform` and `identity`; later entries overwrite earlier ones, as in Cassandra's
and SARSOP's parsers.  Rewards that depend on the observation are turned into
R(s, a, s2) = Σ_o O(s2, a, o) R(s, a, s2, o), which every solver sees the same way.

The reader builds sparse tables: it records the entries in order (single cells, blocks, and
for T and O the patterns an entry sets to zero) and resolves them with "last writer wins"
per cell, with numpy; rewards are resolved only on the transitions T(s, a, s2) > 0, so
`R: * : * : * : * -1` costs one pattern, not |A| |S|² |Ω| cells.  Flat models of 10^5 states
load in seconds.  Only entries that set a whole block to nonzero values (a `uniform`
matrix, a wildcard with a nonzero value) expand to that block, up to `_MAX_CELLS` cells.

The writer is :mod:`.writer`; the reader :mod:`.reader`, with its tokens (:mod:`.tokens`),
its last-writer-wins tables (:mod:`.cells`) and pbcp-dd's annotations (:mod:`.marks`).
"""

from .reader import load_cassandra, read_cassandra
from .writer import MARK, format_number, format_numbers, save_cassandra, write_cassandra

__all__ = ["MARK", "format_number", "format_numbers", "load_cassandra", "read_cassandra", "save_cassandra", "write_cassandra"]
