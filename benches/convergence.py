"""Do the implementations agree on the model, apart from integration error?

Runs the open-loop Table 1 case (the sensitive one: repeated bit bounce) with the project, the
numba peer and scipy DOP853 at decreasing tolerances and prints the summary metrics that differ
at rtol = 1e-6. If the models are the same, the metrics converge to one value as the tolerance
shrinks.

    python benches/convergence.py [--peers-only] [--case open_loop|lqr|impacts]
"""

from __future__ import annotations

import argparse
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "peers"))
sys.path.insert(0, HERE)

import bench_single as bs  # noqa: E402
import numba_peer  # noqa: E402
import scipy_peer  # noqa: E402

TOLERANCES = ((1e-6, 1e-9), (1e-8, 1e-11), (1e-10, 1e-13))
KEYS = ("n_lift_offs", "off_bottom_fraction", "peak_lateral", "min_bit_speed",
        "mean_wob_last_half", "n_impacts", "wall_contact_fraction")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--peers-only", action="store_true")
    ap.add_argument("--case", default="open_loop", choices=tuple(bs.CASES))
    args = ap.parse_args(argv)
    _, ctrl, over = bs.CASES[args.case]
    use_project = not args.peers_only and bs.project_available()[0]
    numba_peer.warm_up()
    print(f"case {args.case}: max_step 0.05 s, outputs every 1 ms")
    print()
    print("| rtol / atol | implementation | n_rhs | events | " + " | ".join(KEYS) + " |")
    print("|" + "---|" * (4 + len(KEYS)))
    for rtol, atol in TOLERANCES:
        rows = []
        if use_project:
            rows.append(("project", bs.run_project(ctrl, 30.0, rtol, atol, 0.05, 1e-3, **over)))
        rows.append(("numba DP5", numba_peer.run_numba(rtol=rtol, atol=atol, controller=ctrl,
                                                       **over)))
        rows.append(("scipy DOP853", scipy_peer.run_scipy("DOP853", rtol=rtol, atol=atol,
                                                          controller=ctrl, **over)))
        for name, r in rows:
            cells = []
            for k in KEYS:
                v = r["summary"][k]
                cells.append(f"{v}" if isinstance(v, int) else f"{v:.6g}")
            print(f"| {rtol:g} / {atol:g} | {name} | {r['n_rhs']} | {r['n_events']} | "
                  + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
