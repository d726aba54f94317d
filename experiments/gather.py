"""Gather a multirun into one table of per-trial summary metrics (CSV and HDF5).

    python experiments/gather.py multirun/2026-12-12/10-00-00 [--out table] [--t0 0.5]
"""

import argparse
import logging
import sys

from mdcwarp.io.gather import gather, write_table


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("root", help="folder to search for results.h5 files (e.g. a Hydra multirun folder)")
    p.add_argument("--out", default=None, help="output stem (default: ROOT/gathered)")
    p.add_argument("--t0", type=float, default=0.5, help="metrics over frames after this time [s]")
    a = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    rows, incomplete = gather(a.root, a.t0)
    for f in incomplete:
        logging.warning("skipped incomplete result %s (interrupted job?)", f)
    if not rows:
        logging.error("no complete results under %s", a.root)
        return 1
    csv_path, h5_path = write_table(rows, a.out or f"{a.root.rstrip('/')}/gathered")
    jobs = len({r["job"] for r in rows})
    logging.info("gathered %d trial(s) from %d job(s): %s, %s", len(rows), jobs, csv_path, h5_path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
