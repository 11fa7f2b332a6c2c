"""The parity study's trainings (and tests), in plan order, without the report (that is
``tombo reproduce --only parity``): for a budget cut short, one run at a time.

    python -m tombo_experiments.parity_train --out DIR [--upto N] [--test]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from tombo_experiments.parity import BASELINE_SEEDS, plan, run, summary, train_all
from tombo_experiments.reproduce import Reproduction


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="the parity study's trainings (and tests), in plan "
                                "order, without the report (tombo reproduce --only parity)")
    p.add_argument("--out", required=True, type=Path)
    p.add_argument("--threads", type=int, default=0)
    p.add_argument("--baseline-seeds", type=int, default=BASELINE_SEEDS)
    p.add_argument("--upto", type=int, default=None,
                   help="the first UPTO study runs of the plan only (parity.STUDIES: the steady "
                   "wind, the variations, the turbulent wind)")
    p.add_argument("--test", action="store_true",
                   help="then fly (and cache) every test of these runs")
    args = p.parse_args(argv)
    rep = Reproduction(args.out, quick=False, threads=args.threads or None,
                       log=lambda text: print(text, file=sys.stderr, flush=True))
    if args.test:
        r = run(rep, args.baseline_seeds, upto=args.upto)
        print(json.dumps(summary(r), indent=1), flush=True)
        return 0
    items = plan(args.baseline_seeds)
    if args.upto is not None:
        items = items[:args.baseline_seeds + args.upto]
    for name, path in train_all(rep, items).items():
        print(f"{name}: {path}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
