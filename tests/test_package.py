"""The package's surface: `import pbcp_dd` gives the stages on first use, without loading
clingo or dd until one is used (run in a fresh interpreter, so other tests' imports do not
count)."""

from __future__ import annotations

import subprocess
import sys


def test_stages_load_on_first_use() -> None:
    code = ("import sys, pbcp_dd\n"
            "assert 'clingo' not in sys.modules and 'dd' not in sys.modules\n"
            "assert callable(pbcp_dd.solve.solve) and callable(pbcp_dd.compile.compile_factored)\n"
            "assert pbcp_dd.solve is sys.modules['pbcp_dd.solve']\n"
            "try:\n    pbcp_dd.no_such_stage\nexcept AttributeError as error:\n    print(error)\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "module 'pbcp_dd' has no attribute 'no_such_stage'"
