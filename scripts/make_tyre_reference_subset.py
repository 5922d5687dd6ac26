"""Write tests/tyre/data/mf_reference_subset.csv: every 16th row of the shared MFeval reference CSV.

The subset (BSD-3-Clause, derived from the MFeval sample files) lets the repository's own tests check the Magic
Formula against MFeval without ../shared. Usage: python scripts/make_tyre_reference_subset.py [SHARED_DIR]
"""

import pathlib
import sys

REPO = pathlib.Path(__file__).resolve().parents[1]
STEP = 16


def main() -> None:
    shared = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else REPO.parent / "shared"
    lines = (shared / "data/tyres/reference/mf_reference.csv").read_text().splitlines()
    out = REPO / "tests/tyre/data/mf_reference_subset.csv"
    out.write_text("\n".join([lines[0], *lines[1::STEP]]) + "\n")
    print(f"wrote {out} ({len(lines[1::STEP])} rows)")


if __name__ == "__main__":
    main()
