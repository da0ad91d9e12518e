"""Archive complete cached rows of `hybrid-eval` (e.g. an extra row run with --only) as <name>.json.gz, the
episodes without their timing series (hybrid_planner_ros/eval/archive.py), for scripts/row_comparison.py
once the cache is gone. `hybrid-eval study` archives its own two rows in <out>/study/rows/.

    .venv/bin/python scripts/archive_rows.py OUT_DIR CACHE_ROW.json [CACHE_ROW.json ...]
"""

import sys
from pathlib import Path

from hybrid_planner_ros.eval.archive import RowFileError, read_row, write_row_archive


def main() -> None:
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    out = Path(sys.argv[1])
    for name in sys.argv[2:]:
        source = Path(name)
        try:
            path = write_row_archive(read_row(source), out / f"{source.name.removesuffix('.json')}.json.gz")
        except RowFileError as error:
            sys.exit(f"{source}: {error}")
        print(f"{source} -> {path} ({path.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
