"""Turn perturbed-evaluation CSVs into the paper's Table 1 and Figures 1-5.

Example::

    python scripts/report.py runs/results -o runs/report

Writes ``table1.md``, ``table1.csv``, ``ranks.csv``, ``nominal.csv`` (each seed at the unperturbed
value), ``table1_per_task.csv`` (with several envs: each env's Table 1 alone, also in ``report.md``),
``paper_comparison.md`` (Table 1 beside the paper's), ``report.md`` and the figures
(``fig1_iqm.png``, ``fig2_rank_distribution.png``, ``fig3_dynamic_vs_fixed.png`` when the
results hold a dynamic/fixed pair, ``fig4_robustness.png``, ``fig5_rank_by_env.png``).
See :mod:`sb3_mpac.evaluation.report` for the statistics.
"""

from __future__ import annotations

import argparse
import sys

from sb3_mpac.evaluation.perturbed import DEFAULT_COST_LIMIT


def build_parser() -> argparse.ArgumentParser:
    formatter = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=formatter)
    parser.add_argument("results", nargs="+", help="results CSV files or folders (searched for *.csv)")
    parser.add_argument("-o", "--out", default="runs/report", help="output folder (default: runs/report)")
    parser.add_argument("--reference", default="mpo", help="method to normalize to (default: mpo)")
    parser.add_argument("--cost-limit", type=float, default=DEFAULT_COST_LIMIT, help="episode cost budget B")
    parser.add_argument("--reps", type=int, default=2000, help="bootstrap replications (default: 2000)")
    parser.add_argument("--seed", type=int, default=0, help="bootstrap seed")
    parser.add_argument("--methods", nargs="+", default=None, help="only these method labels")
    parser.add_argument("--skip-bad-rows", action="store_true", help="drop (and list) bad or duplicate rows")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from sb3_mpac.evaluation.report import make_report

    try:
        out = make_report(
            args.results,
            args.out,
            reference=args.reference,
            cost_limit=args.cost_limit,
            reps=args.reps,
            seed=args.seed,
            skip_bad_rows=args.skip_bad_rows,
            methods=args.methods,
        )
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(out["markdown"])
    for note in out["notes"]:
        print(f"note: {note}")
    print(f"\nReport written to {args.out}/:")
    for name, path in out["files"].items():
        print(f"  {name:11s} {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
