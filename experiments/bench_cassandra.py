"""Load times of the `.pomdp` reader: SARSOP's examples and generated rings of many states.

Prints one line per file (best of `--repeat` loads; the text is read from disk once).
SARSOP's examples are taken from $SARSOP_DIR/examples/POMDP when SARSOP_DIR is set.

    python experiments/bench_cassandra.py
    SARSOP_DIR=~/sarsop python experiments/bench_cassandra.py --states 100000 1000000
"""

from __future__ import annotations

import argparse
import io
import os
import time
from pathlib import Path

from pbcp_dd.io.cassandra import read_cassandra, write_cassandra

SARSOP_EXAMPLES = ["Tiger.pomdp", "Hallway.pomdp", "Hallway2.pomdp", "TagAvoid.pomdp"]


def ring(n: int) -> str:
    """`n` states on a ring, two actions moving to either neighbour, two observations."""
    lines = ["discount: 0.95", "values: reward", f"states: {n}", "actions: cw ccw", "observations: far home",
             "start: uniform"]
    for action, step in (("cw", 1), ("ccw", -1)):
        lines.extend(f"T: {action} : {s} : {(s + step) % n} 0.9\nT: {action} : {s} : {(s - step) % n} 0.1"
                     for s in range(n))
    lines.extend(f"O: * : {s} : {'home' if s == 0 else 'far'} 1" for s in range(n))
    lines += ["R: * : * : * : * -1", "R: * : * : 0 : * 10"]
    return "\n".join(lines) + "\n"


def best_load(text: str, name: str, repeat: int) -> tuple[float, tuple[int, int, int], int]:
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        model = read_cassandra(text, name)
        best = min(best, time.perf_counter() - start)
    return best, model.sizes, len(model.trans_a_s_s2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--states", nargs="+", type=int, default=[100_000])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--written", action="store_true",
                        help="also load each ring as pbcp-dd's writer writes it (one entry per nonzero)")
    args = parser.parse_args()
    texts: list[tuple[str, str]] = []
    directory = os.environ.get("SARSOP_DIR")
    if directory:
        for name in SARSOP_EXAMPLES:
            path = Path(directory) / "examples" / "POMDP" / name
            if path.is_file():
                texts.append((name, path.read_text(encoding="utf-8")))
    else:
        print("SARSOP_DIR is not set: SARSOP's examples are left out")
    for n in args.states:
        text = ring(n)
        texts.append((f"ring of {n}", text))
        if args.written:
            out = io.StringIO()
            write_cassandra(read_cassandra(text), out)
            texts.append((f"ring of {n}, written", out.getvalue()))
    print(f"{'file':<24} {'MB':>7} {'|S|':>8} {'|A|':>4} {'|O|':>4} {'nnz T':>9} {'seconds':>8}")
    for name, text in texts:
        seconds, (n_s, n_a, n_o), nonzeros = best_load(text, name, args.repeat)
        print(f"{name:<24} {len(text) / 1e6:7.1f} {n_s:8} {n_a:4} {n_o:4} {nonzeros:9} {seconds:8.3f}")


if __name__ == "__main__":
    main()
