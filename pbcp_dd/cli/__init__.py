"""The `pbcp-dd` command line, one module per group of commands.

:mod:`.app` is the entry point (errors to exit codes, warnings printed once),
:mod:`.parser` the grammar of every command, :mod:`.compiling` the `compile` command and
its writers, :mod:`.descriptions` the commands about a description (`info`, `translate`,
`diff`, `bench`), :mod:`.planning` those on a POMDP (`solve`, `simulate`, `query`,
`policy-graph`) and :mod:`.common` what they share (constants, atomic output files).
"""

from __future__ import annotations

import os

# The solver multiplies small matrices: BLAS threads only cost (measured: the same wall time,
# twice the CPU time).  Set before numpy is imported; an explicit setting wins.
for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

from .app import COMMANDS, main  # noqa: E402
from .compiling import FACTORED_FORMATS, OUTPUT_FORMATS  # noqa: E402
from .parser import build_parser  # noqa: E402
from .planning import MODEL_FILES  # noqa: E402

__all__ = ["COMMANDS", "FACTORED_FORMATS", "MODEL_FILES", "OUTPUT_FORMATS", "build_parser", "main"]
