"""Regenerate the golden benchmark rows that tests/bench/test_golden_rows.py pins.

    python benchmarks/golden_rows.py            # prints the rows and the differences to the pinned ones
    python benchmarks/golden_rows.py --write    # pins them (only on a deliberate change of behaviour)

Seed 0, one trial per world and method, the methods without a network (their rows do not depend on
the CPU's float kernels for convolutions): what a refactor must leave unchanged.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "bench"))

from golden import GOLDEN_FILE, compute_rows, differences  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--write", action="store_true", help="pin the rows computed now")
    args = ap.parse_args()
    rows = compute_rows()
    for r in rows:
        print(json.dumps(r))
    if args.write:
        GOLDEN_FILE.write_text(json.dumps(rows, indent=1) + "\n")
        print(f"pinned {len(rows)} rows in {GOLDEN_FILE}")
    elif GOLDEN_FILE.exists():
        diff = differences(json.loads(GOLDEN_FILE.read_text()), rows)
        print("\n".join(diff) if diff else "no differences to the pinned rows")


if __name__ == "__main__":
    main()
