"""Exact nearest neighbour in the planners' trees: the k-d tree index against the brute-force
scan it replaces, side by side in one run (one core).

For trees of ``--sizes`` nodes (uniform in the Elfin 5's joint limits, grown one node at a
time as a planner grows them, so the index is rebuilt as it would be), ``--queries`` uniform
queries: µs per query with ``NodeBuffer.nearest`` (index plus the scan of the newest nodes)
and with the scan over all nodes, their ratio, and whether every answer agreed (it must:
the index returns the scan's answer, ties included).  Also the index's build time.

    python benchmarks/nearest_neighbour.py
    python benchmarks/nearest_neighbour.py --sizes 1000,100000 --queries 5000
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ertchd.planners._tree import NodeBuffer, _nearest
from ertchd.robot import JOINT_LIMITS

_clock = time.process_time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="500,2000,10000,40000,100000")
    ap.add_argument("--queries", type=int, default=3000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    lo, hi = JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1]
    print(f"{'nodes':>7} {'indexed':>8} {'index µs':>9} {'scan µs':>8} {'ratio':>6} {'build ms':>9}  agree")
    for n in (int(x) for x in args.sizes.split(",")):
        tree = NodeBuffer(6)
        for q in rng.uniform(lo, hi, (n, 6)):
            tree.add(q, -1)
            if tree.size % 97 == 0:
                tree.nearest(q)  # as a planner queries while it grows: rebuilds happen here
        qs = rng.uniform(lo, hi, (args.queries, 6))
        t0 = _clock()
        got = [tree.nearest(q) for q in qs]
        t_index = (_clock() - t0) / len(qs)
        scratch = np.empty(tree.capacity)
        t0 = _clock()
        want = [_nearest(tree._cols, 0, tree.size, q, scratch) for q in qs]
        t_scan = (_clock() - t0) / len(qs)
        indexed = tree._indexed
        t0 = _clock()
        tree._index(tree.size)
        t_build = _clock() - t0
        print(f"{n:7d} {indexed:8d} {1e6 * t_index:9.2f} {1e6 * t_scan:8.2f} "
              f"{t_scan / t_index:6.1f} {1e3 * t_build:9.1f}  {got == want}")


if __name__ == "__main__":
    main()
