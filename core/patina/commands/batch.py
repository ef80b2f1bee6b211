"""``patina batch``: a job file of ``patina`` commands on warm local workers or a Dask cluster."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from ..errors import InputError


def _workers(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return value


def _read_lines(path: str) -> list[str]:
    try:
        return Path(path).read_text(encoding="utf-8").splitlines()
    except FileNotFoundError:
        raise InputError("JOBS", "an existing job file", path, "not found") from None
    except (OSError, UnicodeDecodeError) as err:
        raise InputError("JOBS", "a readable UTF-8 job file", path, str(err)) from None


def write_sweep(args: argparse.Namespace) -> int:
    """Write the job file of a sweep spec, and the folders its outputs go to."""
    from .. import batch
    from ..image import write_atomic

    try:
        spec = json.loads(Path(args.sweep).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as err:
        raise InputError("--sweep", "a readable JSON sweep spec", args.sweep, str(err)) from None
    if Path(args.jobs).resolve() == Path(args.sweep).resolve():
        raise InputError("JOBS", "a different file from --sweep", args.jobs)
    lines = batch.sweep(spec)
    folders = set()
    for job in batch.parse_jobs(lines):
        argv = job.argv
        folders.update(Path(argv[i + 1]).parent for i, a in enumerate(argv[:-1])
                       if a in spec["outputs"])
    for folder in sorted(folders):
        folder.mkdir(parents=True, exist_ok=True)
    header = f"# patina batch --sweep {args.sweep}: {len(lines)} jobs\n"
    write_atomic(args.jobs, (header + "".join(f"{line}\n" for line in lines)).encode(), "JOBS")
    if not args.quiet:
        print(f"wrote {len(lines)} jobs to {args.jobs}")
    return 0


def run(args: argparse.Namespace) -> int:
    if args.sweep:
        return write_sweep(args)
    from .. import batch
    from ..progress import tqdm_progress

    if args.scheduler and args.workers:
        raise InputError("--workers", "no --workers with --scheduler (the cluster's workers "
                         "run the jobs)", args.workers)
    lines = _read_lines(args.jobs)
    start = time.perf_counter()
    interrupted = False
    with tqdm_progress("batch", disable=True if args.quiet else None, eta=True) as progress:
        try:
            outcomes = batch.run(lines, workers=args.workers, scheduler=args.scheduler,
                                 journal=batch.journal_path(args.jobs), force=args.force,
                                 progress=progress)
        except batch.Interrupted as stop:
            outcomes, interrupted = stop.outcomes, True
    failed = [o for o in outcomes if o.status == "failed"]
    for outcome in failed:
        print(outcome.report_line(), file=sys.stderr)
    counts = {s: sum(o.status == s for o in outcomes) for s in ("done", "skipped", "failed",
                                                                "not run")}
    summary = (f"{len(outcomes)} jobs: {counts['done']} done, {counts['skipped']} skipped, "
               f"{counts['failed']} failed"
               + (f", {counts['not run']} not run (interrupted)" if interrupted else "")
               + f", {time.perf_counter() - start:.1f} s")
    if interrupted:
        print(summary, file=sys.stderr)
    elif not args.quiet:
        print(summary)
    if interrupted:
        return 130
    return 1 if failed else 0


def register(sub) -> None:
    parser = sub.add_parser(
        "batch", help="run a job file of patina commands on many images",
        description="Run a job file: each line holds one patina subcommand's arguments, as "
        "typed after 'patina' (shell quoting; blank lines and # comments skipped), for the "
        "subcommands that write files. Jobs run on warm local worker processes (or a Dask "
        "cluster with --scheduler), each writing the bytes it writes alone; a failing job "
        "fails alone (reported as 'line N: ...', exit status 1). A rerun skips jobs whose "
        "command line, inputs and outputs are as the journal JOBS.txt.journal recorded them.")
    parser.add_argument("jobs", metavar="JOBS.txt",
                        help="the job file (with --sweep: the job file to write)")
    parser.add_argument("--workers", type=_workers, metavar="N",
                        help="local worker processes (default: the cores, fewer when the jobs' "
                        "working sets would not fit in free memory)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run on the Dask distributed cluster whose scheduler is at "
                        "ADDRESS (tcp://host:8786); its workers must see the same paths")
    parser.add_argument("--force", action="store_true",
                        help="rerun every job, even those done and unchanged")
    parser.add_argument("--sweep", metavar="SPEC.json",
                        help="write JOBS.txt from a sweep spec (images x seeds x parameters) "
                        "instead of running it")
    parser.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    parser.set_defaults(func=run)
