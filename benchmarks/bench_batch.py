"""Batch throughput: 24 stains jobs at 1024 x 768 on 1 and 2 local workers and a LocalCluster.

Same run, side by side: each job alone in this (warm) process, the job file on
a local pool of 1 and of 2 warm workers (target: 2 workers at least 1.7x one on
a 2-core machine), and on a ``distributed.LocalCluster`` of two worker processes
of one thread (target: within 15 % of the 2-worker pool). The cluster is started, and runs
four jobs to load the methods and their kernels, before the clock, as a cluster is already
running when a batch is sent to it; it is closed after its run: idle, its four processes took
CPU from the pools' runs, and the two-worker pool's speed-up read 1.62-1.79x beside it where
it reads 1.70-2.02x without it.
The machine's own ceiling is measured in each round beside them: a loop of arithmetic
that shares nothing (no memory traffic, no I/O) in one process, then in two at once; on
two free cores two processes finish two loops in the time of one (2.0x), and what this
virtual machine gives instead bounds what two workers can give.
The three run one after the other in each of ``--rounds`` rounds (every other round in the
reverse order), and the ratios are taken
round by round (their median is the figure): this virtual machine's cores change speed from
one minute to the next, which a single run of each would read as a speed-up or a loss.
Per-job overhead (target <= 0.2 s): the time from sending a job to a worker to its
outcome, less the job's own work in the worker (the command, reading to writing).
Beside each pool's wall time, its workers' CPU time (user + system) and the cores
they got (CPU / wall): on a machine other sessions share, the kernel's autogroups
give each session an equal share of the cores however many processes it runs, so
2 workers can only beat 1 by what that share allows.
The last table estimates 100,000 images on N machines from the measured time and
peak memory per image. The wall: the bundled cement-block photo, resized.

    make bench BENCH_ARGS="batch"            # --jobs 24 --rounds 9 (defaults)
"""

from __future__ import annotations

import argparse
import logging
import os
import resource
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
from _common import print_table

from patina import batch
from patina.cli import main as patina_main
from patina.image import save
from patina.samples import load_sample

SIZE = (1024, 768)
SOURCE = "40,30 980,44"


def _lines(folder: str, jobs: int) -> list[str]:
    return [f"stains wall.png --source {shlex.quote(SOURCE)} --out {folder}/{k:02d}.png "
            f"--seed {k}" for k in range(jobs)]


def _timed(lines: list[str], cwd: Path, **kwargs) -> tuple[float, list[batch.Outcome]]:
    start = time.perf_counter()
    outcomes = batch.run(lines, cwd=cwd, **kwargs)
    elapsed = time.perf_counter() - start
    bad = [o.report_line() for o in outcomes if o.status != "done"]
    if bad:
        raise SystemExit("batch benchmark: jobs failed: " + "; ".join(bad))
    return elapsed, outcomes


def _on_cluster(lines: list[str], warm_up: list[str], cwd: Path) -> float:
    """The batch's wall time on a two-worker LocalCluster that has run ``warm_up`` before
    the clock (a cluster is already running, and has loaded the methods and their kernels,
    when a batch is sent to it), closed after it: an idle cluster's processes (heartbeats,
    system monitors) would otherwise take CPU from the local pools' runs, the two-worker
    one's most (no core is left idle to absorb them)."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=logging.CRITICAL) as cluster:
        _timed(warm_up, cwd, scheduler=cluster.scheduler_address)
        return _timed(lines, cwd, scheduler=cluster.scheduler_address)[0]


def _children_cpu() -> float:
    """CPU seconds (user + system) of this process's finished children (the pool's workers)."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _autogroups() -> str:
    """Whether the kernel shares the cores per session (Linux's autogroups), for the note."""
    try:
        on = Path("/proc/sys/kernel/sched_autogroup_enabled").read_text().strip() == "1"
    except OSError:
        return ""
    return "; the kernel's autogroups (a share of the cores per session) " + ("on" if on else
                                                                              "off")


# The machine's own ceiling: a loop of arithmetic (no memory traffic, no I/O), timed inside
# the process, run by one process alone and by two at once.
_ARITHMETIC = """
import time
t = time.perf_counter()
x = 0
for i in range(3_000_000):
    x = (x * 31 + i) % 1_000_003
print(time.perf_counter() - t)
"""


def _arithmetic(processes: int) -> float:
    """Seconds the arithmetic loop takes in each of ``processes`` run at once (their mean)."""
    runs = [subprocess.Popen([sys.executable, "-c", _ARITHMETIC], stdout=subprocess.PIPE,
                             text=True) for _ in range(processes)]
    return statistics.mean(float(run.communicate()[0]) for run in runs)


def _ceiling(repeats: int = 5) -> float:
    """How much faster two processes finish two loops than one process finishes them: what
    this machine's two cores give work that shares nothing (2.0 on two free cores). One
    and two processes alternate ``repeats`` times (the cores' speed drifts); medians."""
    alone, pair = [], []
    for _ in range(repeats):
        alone.append(_arithmetic(1))
        pair.append(_arithmetic(2))
    return 2 * statistics.median(alone) / statistics.median(pair)


def _same_bytes(cwd: Path, a: str, b: str, jobs: int) -> bool:
    return all((cwd / a / f"{k:02d}.png").read_bytes() == (cwd / b / f"{k:02d}.png").read_bytes()
               for k in range(jobs))


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(prog="bench_batch")
    parser.add_argument("--jobs", type=int, default=24)
    parser.add_argument("--rounds", type=int, default=9, help="rounds of the three runs")
    args, _ = parser.parse_known_args(argv)
    load = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        cwd = Path(tmp)
        wall = cv2.resize(load_sample("cement_blocks"), SIZE, interpolation=cv2.INTER_AREA)
        save(cwd / "wall.png", np.clip(wall, 0, 1).astype(np.float32))
        (cwd / "alone").mkdir()
        # Alone, in this process once warm (the first run loads the kernels): every job, as
        # a job's time depends on its seed (0.28-0.5 s), and the pools' medians are over all.
        batch.warm()
        alone = []
        home = os.getcwd()
        try:
            os.chdir(cwd)
            for line in _lines("alone", args.jobs):
                start = time.perf_counter()
                patina_main([*shlex.split(line), "--quiet"])
                alone.append(time.perf_counter() - start)
        finally:
            os.chdir(home)
        t_alone = statistics.median(alone[1:])
        # The pool of one first: RUSAGE_CHILDREN's peak is then its worker's.
        # A worker's start (spawn, imports, warm-up) in CPU time: a pool of one whose one
        # job fails at once in the worker (its image missing).
        cpu = _children_cpu()
        batch.run([f"stains missing.png --source {shlex.quote(SOURCE)} --out x.png"], cwd=cwd,
                  workers=1)
        start_cpu = _children_cpu() - cpu
        # Rounds of the three, one after the other: this virtual machine's cores change speed
        # over a minute (a job's CPU time varies by up to 1.7x between runs minutes apart),
        # so each round's ratios compare runs made under the same conditions.
        times: dict[str, list[float]] = {"one": [], "two": [], "dask": []}
        ceilings = []
        cpus: dict[str, float] = {"one": 0.0, "two": 0.0}
        ways = [("one", {"workers": 1}), ("two", {"workers": 2}), ("dask", None)]
        for r in range(args.rounds):
            ceilings.append(_ceiling())
            # every other round in the reverse order: a drift of the cores' speed over
            # a round then favours each way as often as it hurts it
            for how, options in ways if r % 2 == 0 else ways[::-1]:
                (cwd / f"{how}{r}").mkdir()
                if options is None:
                    (cwd / f"warm{r}").mkdir()
                    times[how].append(_on_cluster(_lines(f"{how}{r}", args.jobs),
                                                  _lines(f"warm{r}", 4), cwd))
                    continue
                cpu = _children_cpu()
                seconds, outcomes = _timed(_lines(f"{how}{r}", args.jobs), cwd, **options)
                times[how].append(seconds)
                cpus[how] += _children_cpu() - cpu
                if (r, how) == (0, "one"):
                    one = outcomes  # RUSAGE_CHILDREN's peak is then its worker's
                    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024
        same = _same_bytes(cwd, "alone", "one0", args.jobs) and all(
            _same_bytes(cwd, "one0", f"{how}{r}", args.jobs)
            for how in times for r in range(args.rounds))
    overhead = [o.wall - o.seconds for o in one[1:]]
    work = statistics.median(o.seconds for o in one[1:])
    uptime = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    note = (f"{args.jobs} jobs `patina stains` at {SIZE[0]} x {SIZE[1]} (seeds 0..{args.jobs - 1}"
            f"); load average before the run {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; after: "
            f"{uptime}{_autogroups()}. Outputs identical in all four ways: {same}.")
    t1, t2, td = (statistics.median(times[how]) for how in ("one", "two", "dask"))
    cpu1, cpu2 = (cpus[how] / args.rounds for how in ("one", "two"))
    speedups = [a / b for a, b in zip(times["one"], times["two"], strict=True)]
    cluster = [a / b for a, b in zip(times["dask"], times["two"], strict=True)]
    rows = [
        ("alone, in-process (warm)", t_alone * args.jobs, t_alone, 1.0, "", ""),
        ("pool, 1 worker", t1, t1 / args.jobs, 1.0, cpu1 / args.jobs, cpu1 / t1),
        ("pool, 2 workers", t2, t2 / args.jobs, t1 / t2, cpu2 / args.jobs, cpu2 / t2),
        ("LocalCluster, 2 workers x 1 thread", td, td / args.jobs, t1 / td, "", ""),
    ]
    print_table(f"batch: {args.jobs} stains jobs, median of {args.rounds} rounds (alone's "
                "total: its median job x the jobs)",
                ("how", "wall s", "s per job", "speed-up over 1 worker", "workers' CPU s per job",
                 "cores got (CPU / wall)"), rows, note=note)
    print(f"2 workers / 1 worker, round by round: "
          f"{', '.join(f'{x:.2f}x' for x in speedups)}; median {statistics.median(speedups):.2f}x"
          f" (target >= 1.7x on 2 cores); the machine's own ceiling, the same rounds (two "
          f"processes of arithmetic sharing nothing, against one): "
          f"{', '.join(f'{x:.2f}x' for x in ceilings)}; median "
          f"{statistics.median(ceilings):.2f}x; LocalCluster / pool of 2: "
          f"{', '.join(f'{x:.2f}' for x in cluster)}; median {statistics.median(cluster):.2f} "
          "(target within 15 %: <= 1.15)")
    print_table("batch: per-job overhead on the pool of 1 (job 1, the kernels' first load, left "
                "out)", ("measure", "s"),
                [("job's own work in the worker, median", work),
                 ("job alone in-process, median", t_alone),
                 ("overhead per job (sent -> outcome, less the work), median",
                  statistics.median(overhead)),
                 ("overhead per job, max", max(overhead)),
                 ("pool start and first job's extra ((wall - sum of jobs' walls))",
                  times["one"][0] - sum(o.wall for o in one)),
                 ("a worker's start, CPU s (spawn, imports, warm-up)", start_cpu)],
                note="target: overhead per job <= 0.2 s")
    _estimate((cpu2 - 2 * start_cpu) / args.jobs, peak)


def _estimate(seconds: float, peak: int) -> None:
    """100,000 images on N machines of 16 cores and 64 GiB, from the measured figures.

    ``seconds``: the CPU time per job of two workers side by side (caches and memory
    bandwidth shared; their starts taken off), which a shared machine's load leaves as it
    is where it stretches the wall time; a machine with a worker per free core does a job
    per core in that time.
    """
    cores, memory = 16, 64 * 2**30
    per_machine = min(cores, int(memory // peak))
    rows = []
    for machines in (1, 10, 100):
        hours = 100_000 * seconds / (machines * per_machine) / 3600
        rows.append((machines, per_machine * machines, hours, hours * machines))
    print_table("batch: estimate for 100,000 stains images at 1024 x 768",
                ("machines", "workers", "hours", "machine-hours"), rows,
                note=f"from {seconds:.2f} CPU s per image (2 workers side by side, their starts "
                f"taken off), peak worker "
                f"memory {peak / 2**20:.0f} MiB, 16-core 64 GiB machines "
                f"({per_machine} workers each)")
