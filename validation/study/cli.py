"""``railhunt study STUDY [--report DIR] [--scheduler ADDRESS] [--workers N] [--new] [--folder DIR]``.

Exit codes as every railhunt command (:mod:`validation.cli_common`): 0 every sample has its
result; 1 some samples failed (their rows say why; the first reasons are printed); 2 bad input
(the study file, the folder of another study without --new); 130 Ctrl-C (the finished batches are
kept: the same command resumes).
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter

from validation.cli_common import EXIT_FAILED, EXIT_OK, UsageError, check_output_dir

HELP = "parameter study of a case (designs from SALib) on Dask, into a resumable Parquet dataset"
DESCRIPTION = ("Run a study file (or a built-in study: uneven_wear_car): the design's samples of the base case, "
               "each sample's linear critical speed with every crossing and its mode class, on a Dask LocalCluster "
               "or an existing scheduler. Results stream into a Parquet dataset in the study folder; the same "
               "command after an interruption runs only what is missing. --nonlinear adds each sample's nonlinear "
               "critical speed (bisection from its linear V_cr, 100-1000 times dearer). --report adds design "
               "proposals from the eigenvalue sensitivities and an interactive page (study.html).")


def add_study_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("study", help="study file (TOML) or built-in study name")
    p.add_argument("--report", metavar="DIR", help="write the report (figures, SUMMARY.md, summary.json) to DIR")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on an existing Dask scheduler (tcp://host:8786); "
                                                          "default a local cluster")
    p.add_argument("--workers", type=int, metavar="N", help="local cluster: worker processes (default one per core); "
                                                           "with --scheduler: wait for N workers")
    p.add_argument("--folder", metavar="DIR", help="study folder (default ./NAME.study)")
    p.add_argument("--nonlinear", action="store_true", help="also each sample's nonlinear critical speed (settings "
                                                           "in the study file's [nonlinear] table)")
    p.add_argument("--new", action="store_true", help="discard the folder's results (also those of a changed study "
                                                      "file) and start again")
    p.add_argument("--debug", action="store_true", help="show tracebacks")


def cmd_study(args) -> int:
    from validation.study import ParameterStudy

    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers: got {args.workers}, expected an integer >= 1")
    report = None if args.report is None else check_output_dir("--report", args.report)  # before running
    study = ParameterStudy(args.study, folder=args.folder, nonlinear=args.nonlinear)
    frame = study.run(scheduler=args.scheduler, workers=args.workers, new=args.new)
    run = study.last_run
    counts = Counter(frame["status"])
    print(f"study {study.study.name}: {len(frame)} of {run.n_samples} samples in {run.folder} ("
          + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) + f"); {run.n_run} run now")
    if report is not None:
        summary = study.report(report, progress=lambda line: print(line, file=sys.stderr, flush=True))
        print(f"report written to {report} ({len(summary['figures'])} figures, SUMMARY.md, summary.json, "
              f"{summary.get('page')})")
    code = EXIT_OK
    if run.n_failed:
        reasons = Counter(frame.loc[frame["status"] == "failed", "error"].fillna("?"))
        for reason, n in reasons.most_common(3):
            print(f"railhunt: {n} sample{'s' if n != 1 else ''} failed: {reason}", file=sys.stderr)
        print(f"railhunt: {run.n_failed} of {run.n_samples} samples failed (status 'failed', reason in the "
              "'error' column)", file=sys.stderr)
        code = EXIT_FAILED
    if study.study.compute == "nonlinear":
        from validation.study.nonlinear import NL_FAILURES

        bad = frame[frame["nl_status"].isin(NL_FAILURES)]
        for reason, n in Counter(bad["nl_error"].fillna("?")).most_common(3):
            print(f"railhunt: {n} nonlinear search{'es' if n != 1 else ''} failed: {reason}", file=sys.stderr)
        if len(bad):
            print(f"railhunt: {len(bad)} of {run.n_samples} samples have no nonlinear critical speed because its "
                  "search failed (nl_status 'failed' or 'error', reason in 'nl_error')", file=sys.stderr)
            code = EXIT_FAILED
    return code


__all__ = ["DESCRIPTION", "HELP", "add_study_arguments", "cmd_study"]
