"""Print a Markdown table of a summary.csv (means over every seed): the README's tables.

python scripts/results_table.py results/paper/summary.csv

The table is :func:`results_tables.summary_table`'s, the one ``results_tables.py`` writes.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from results_tables import summary_table  # noqa: E402


def main(path: str) -> int:
    print(summary_table(Path(path)), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
