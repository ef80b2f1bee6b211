"""``patina batch`` and :mod:`patina.batch`: the same bytes as alone, failures alone, resuming."""

from __future__ import annotations

import json
import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from patina import InputError, batch
from patina.batch import memory, worker
from patina.cli import main
from patina.image import save

SOURCE = "--source '4,4 44,6'"


def _scene(folder: Path) -> None:
    rng = np.random.default_rng(7)
    save(folder / "wall.png", rng.uniform(0.3, 0.8, (40, 64, 3)).astype(np.float32))
    save(folder / "brick.png", rng.uniform(0.2, 0.9, (36, 48, 3)).astype(np.float32))
    roi = np.zeros((40, 64), np.float32)
    roi[5:35, 5:55] = 1
    save(folder / "roi.png", roi)


JOBS = [
    "# two stains and a weathering, a bad input, a refused output, no output option",
    f"stains wall.png {SOURCE} --out out/s0.png --seed 0",
    f"stains brick.png {SOURCE} --out out/s1.png --deposits out/d1.png --seed 5 "
    "--water-amount 2",
    "",
    "weather wall.png --roi roi.png --least 10,10 --most 40,20 --out out/w.png --seed 1",
    f"stains missing.png {SOURCE} --out out/s2.png",
    f"stains wall.png {SOURCE} --out wall.png",
    "doctor",
]
GOOD = [1, 2, 4]  # indexes of JOBS' good lines
OUTPUTS = ["s0.png", "s1.png", "d1.png", "w.png"]


@pytest.fixture(scope="module")
def batch_run(tmp_path_factory):
    """The job file run once on two local workers; the same lines run alone, in-process."""
    folder = tmp_path_factory.mktemp("batch")
    _scene(folder)
    (folder / "out").mkdir()
    (folder / "alone").mkdir()
    (folder / "jobs.txt").write_text("\n".join(JOBS) + "\n")
    outcomes = batch.run(JOBS, workers=2, cwd=folder,
                         journal=batch.journal_path(folder / "jobs.txt"))
    cwd = os.getcwd()
    try:
        os.chdir(folder)
        for i in GOOD:
            line = JOBS[i].replace("out/", "alone/")
            assert main([*shlex.split(line), "--quiet"]) == 0
    finally:
        os.chdir(cwd)
    return folder, outcomes


def test_outputs_are_the_bytes_of_each_line_alone(batch_run):
    folder, outcomes = batch_run
    for name in OUTPUTS:
        assert (folder / "out" / name).read_bytes() == (folder / "alone" / name).read_bytes()
    # Different seeds and images give different stains: the comparison can fail.
    assert (folder / "out/s0.png").read_bytes() != (folder / "out/s1.png").read_bytes()
    assert [o.status for o in outcomes] == ["done", "done", "done", "failed", "failed",
                                            "failed"]


def test_failures_fail_alone_with_their_line(batch_run):
    _, outcomes = batch_run
    failed = [o.report_line() for o in outcomes if o.status == "failed"]
    assert failed[0].startswith("line 6: patina stains: error: image: expected an existing")
    assert failed[1].startswith("line 7: patina stains: error: --out: ")
    assert "refusing to overwrite an input" in failed[1]
    assert failed[2].startswith("line 8: expected a patina subcommand that writes files")
    assert "stains" in failed[2] and "doctor" not in failed[2].split("(")[1].split(")")[0]


def test_journal_records_outputs_and_input_hashes(batch_run):
    folder, outcomes = batch_run
    text = batch.journal_path(folder / "jobs.txt").read_text()
    entries = [json.loads(line) for line in text.splitlines()]
    assert sorted(e["line"] for e in entries) == [2, 3, 5]
    s1 = next(e for e in entries if e["line"] == 3)
    assert s1["outputs"] == sorted(str(folder / "out" / n) for n in ("d1.png", "s1.png"))
    import hashlib

    digest = hashlib.sha256((folder / "brick.png").read_bytes()).hexdigest()
    assert s1["inputs"] == {str(folder / "brick.png"): [
        (folder / "brick.png").stat().st_size, (folder / "brick.png").stat().st_mtime_ns,
        digest]}
    w = next(e for e in entries if e["line"] == 5)
    assert sorted(w["inputs"]) == [str(folder / "roi.png"), str(folder / "wall.png")]
    done = [o for o in outcomes if o.status == "done"]
    assert all(o.seconds > 0 and o.wall >= o.seconds for o in done)


def test_rerun_skips_what_is_unchanged_and_redoes_what_changed(tmp_path, capsys):
    _scene(tmp_path)
    (tmp_path / "out").mkdir()
    jobs = tmp_path / "jobs.txt"
    jobs.write_text(f"{JOBS[1]}\n{JOBS[2]}\n")  # wall.png -> s0, brick.png -> s1 and d1
    journal = batch.journal_path(jobs)

    def statuses(**kwargs):
        return [o.status for o in batch.run(jobs.read_text().splitlines(), workers=1,
                                             cwd=tmp_path, journal=journal, **kwargs)]

    assert statuses() == ["done", "done"]
    assert statuses() == ["skipped", "skipped"]
    os.utime(tmp_path / "brick.png")  # touched, same contents: still skipped
    assert statuses() == ["skipped", "skipped"]
    before = (tmp_path / "out/s1.png").read_bytes()
    rng = np.random.default_rng(8)
    save(tmp_path / "brick.png", rng.uniform(0.2, 0.9, (36, 48, 3)).astype(np.float32))
    (tmp_path / "out/d1.png").unlink()
    save(tmp_path / "wall.png", np.full((40, 64, 3), 0.5, np.float32))
    assert statuses() == ["done", "done"]  # wall.png and brick.png changed, d1.png gone
    assert (tmp_path / "out/s1.png").read_bytes() != before
    jobs.write_text(jobs.read_text().replace("--seed 0", "--seed 3"))  # a new command line
    assert statuses() == ["done", "skipped"]
    (tmp_path / "out/d1.png").unlink()
    assert statuses() == ["skipped", "done"]  # an output gone
    assert statuses(force=True) == ["done", "done"]
    # The CLI says how many it skipped; a torn last journal line (a kill) is ignored.
    with journal.open("a") as f:
        f.write('{"key": "torn')
    cwd = os.getcwd()
    try:
        os.chdir(tmp_path)
        assert main(["batch", "jobs.txt"]) == 0
    finally:
        os.chdir(cwd)
    assert "2 jobs: 0 done, 2 skipped" in capsys.readouterr().out


def test_inputs_are_the_files_and_folders_named_outputs_excepted(tmp_path):
    for name in ("img.png", "obj.png", "matte/alpha.png", "matte/matte.json", "md/alpha.png",
                 "md/old.txt", "out/c.png"):
        (tmp_path / name).parent.mkdir(exist_ok=True)
        (tmp_path / name).write_bytes(name.encode())
    composite = batch.Job(("reflection-composite", "img.png", "--matte", "matte",
                           "--object=obj.png", "--at", "3,4", "--out", "out/c.png"), 1,
                          str(tmp_path))
    assert worker._named_inputs(composite, [str(tmp_path / "out/c.png")]) == [
        str(tmp_path / n) for n in ("img.png", "matte/alpha.png", "matte/matte.json",
                                    "obj.png")]
    matte = batch.Job(("reflection-matte", "img.png", "--out-dir", "md"), 1, str(tmp_path))
    assert worker._named_inputs(matte, [str(tmp_path / "md/alpha.png")]) == [
        str(tmp_path / "img.png")]  # md/ is the job's output folder


def test_workers_load_only_the_jobs_methods():
    assert batch.memory.method_modules({"patina.commands.stains"}) == ["patina.stains"]
    assert "patina.propagation.propagator" in batch.memory.method_modules(
        {"patina.commands.stains", "patina.commands.propagate"})
    assert len(batch.memory.method_modules({"patina.commands.unknown"})) == 4
    assert batch.memory.method_modules() == batch.memory.method_modules({"x"})


def test_cli_exit_status_and_report(tmp_path, capsys):
    _scene(tmp_path)
    (tmp_path / "out").mkdir()
    (tmp_path / "bad.txt").write_text(f"stains wall.png {SOURCE} --out out/a.png\n"
                                      "stains wall.png --out 'b.png\n")
    (tmp_path / "good.txt").write_text(f"stains wall.png {SOURCE} --out out/c.png\n")
    cwd = os.getcwd()
    try:
        os.chdir(tmp_path)
        assert main(["batch", "bad.txt", "--workers", "1"]) == 1
        captured = capsys.readouterr()
        assert "line 2: cannot read the line's quoting" in captured.err
        assert "2 jobs: 1 done, 0 skipped" in captured.out and "1 failed" in captured.out
        assert main(["batch", "good.txt", "--workers", "1", "--quiet"]) == 0
        assert capsys.readouterr().out == ""
        assert main(["batch", "none.txt"]) == 2
        assert "JOBS: expected an existing job file" in capsys.readouterr().err
        assert main(["batch", "good.txt", "--workers", "2", "--scheduler", "tcp://x:1"]) == 2
        assert "--workers: expected no --workers with --scheduler" in capsys.readouterr().err
    finally:
        os.chdir(cwd)
    assert (tmp_path / "out/a.png").is_file() and (tmp_path / "out/c.png").is_file()


@pytest.mark.parametrize("value", ["0", "-1", "1.5", "1e999", "nan", "", "0x2", "10**9"])
def test_odd_worker_counts_are_one_line_and_exit_2(tmp_path, capsys, value):
    (tmp_path / "jobs.txt").write_text(f"stains wall.png {SOURCE} --out o.png\n")
    with pytest.raises(SystemExit) as exit_:
        main(["batch", str(tmp_path / "jobs.txt"), f"--workers={value}"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("patina batch: error: argument --workers: "
                                                   "expected a whole number >= 1"), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["jobs.txt"]


def test_run_validates_its_arguments():
    with pytest.raises(InputError, match="workers: expected a whole number"):
        batch.run([], workers=0)
    with pytest.raises(InputError, match="scheduler: expected a Dask scheduler address"):
        batch.run([], scheduler="")
    with pytest.raises(InputError, match="jobs: expected job-file lines"):
        batch.run([3])
    with pytest.raises(InputError, match="progress"):
        batch.run([], progress=3)
    assert batch.run(["# nothing", ""]) == []


def test_default_workers_fit_the_free_memory():
    big = 4000 * 3000 * 1524.0  # a 12-megapixel segment job: about 17 GiB
    assert batch.default_workers([1e6] * 10, cores=8, available=64 * 2**30) == 8
    assert batch.default_workers([1e6] * 3, cores=8, available=64 * 2**30) == 3
    assert batch.default_workers([1e6] * 9 + [big], cores=8, available=64 * 2**30) == 3
    assert batch.default_workers([big], cores=8, available=2**30) == 1
    assert batch.default_workers([1e6] * 10, cores=4, available=None) == 4


def test_default_workers_use_the_methods_estimates(tmp_path):
    from patina.cli import build_parser
    from patina.propagation.propagator import WORKING_SET_BYTES_PER_PIXEL as SEGMENT
    from patina.stains import WORKING_SET_BYTES_PER_PIXEL as STAINS

    parser = build_parser()
    _scene(tmp_path)
    stains = parser.parse_args(["stains", "wall.png", "--source", "1,1 5,5", "--out", "o.png"])
    segment = parser.parse_args(["segment", "wall.png", "--scribbles", "s.png", "--out", "o.png"])
    assert memory._bytes_per_pixel(stains) == 24 + STAINS
    assert memory._bytes_per_pixel(segment) == 24 + SEGMENT
    assert memory._image_pixels(stains, str(tmp_path)) == 40 * 64
    assert memory._image_pixels(stains, "/nonexistent") == 0


def test_a_worker_restores_the_global_random_states():
    batch.warm()
    first = np.random.random(3)  # noqa: NPY002 (the global generator a job could move)
    worker._fresh_state()
    assert np.array_equal(np.random.random(3), first)  # noqa: NPY002


def test_interrupt_keeps_finished_jobs_and_leaves_no_partial_output(tmp_path):
    rng = np.random.default_rng(3)
    save(tmp_path / "wall.png", rng.uniform(0.3, 0.8, (200, 260, 3)).astype(np.float32))
    (tmp_path / "out").mkdir()
    lines = [f"stains wall.png --source '10,10 250,10' --water-amount 30 --out out/{k}.png "
             f"--deposits out/{k}_d.png --seed {k}" for k in range(6)]
    (tmp_path / "jobs.txt").write_text("\n".join(lines) + "\n")
    # Ctrl-C's default disposition in the batch, whatever the runner's: a job a shell starts in
    # the background without job control ignores SIGINT, and so would the batch it inherits
    # it to (Python keeps an ignored SIGINT ignored), while the workers set their own.
    proc = subprocess.Popen([sys.executable, "-m", "patina", "batch", "jobs.txt", "--workers",
                             "1"], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 240
    while not (tmp_path / "out/0.png").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert (tmp_path / "out/0.png").exists(), proc.communicate()
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the whole process group
    stopped = time.monotonic()
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, (out, err)  # out: the summary of a run never interrupted
    assert time.monotonic() - stopped < 15
    assert "not run (interrupted)" in err
    written = sorted(p.name for p in (tmp_path / "out").iterdir())
    done = sorted({n.split("_")[0].split(".")[0] for n in written})
    # Every job wrote both its files or neither; no temporary file is left.
    assert written == sorted([f"{k}.png" for k in done] + [f"{k}_d.png" for k in done])
    assert "0" in done and len(done) < 6
    journal = [json.loads(x) for x in (tmp_path / "jobs.txt.journal").read_text().splitlines()]
    assert sorted(str(e["line"] - 1) for e in journal) == done
    assert not [p for p in tmp_path.rglob("*.tmp")]


def test_sweep_is_reproducible_and_names_every_variant(tmp_path):
    _scene(tmp_path)
    spec = {"command": "stains", "images": "*.png", "args": ["--source", "4,4 {stem}_x"],
            "grid": {"--seed": [0, 1]},
            "random": {"count": 2, "seed": 9, "ranges": {"--water-amount": [0.5, 2.0]}},
            "outputs": {"--out": "out/{stem}_{index:02d}_s{seed}.png"}}
    lines = batch.sweep(spec, cwd=tmp_path)
    assert lines == batch.sweep(json.loads(json.dumps(spec)), cwd=tmp_path)
    assert len(lines) == 3 * 2 * 2  # images x seeds x draws
    argv = shlex.split(lines[0])
    assert argv[:4] == ["stains", "brick.png", "--source", "4,4 brick_x"]
    assert argv[-2:] == ["--out", "out/brick_00_s0.png"]
    amounts = [float(shlex.split(x)[shlex.split(x).index("--water-amount") + 1]) for x in lines]
    assert all(0.5 <= a <= 2.0 for a in amounts) and len(set(amounts)) == len(amounts)
    other = batch.sweep({**spec, "random": {**spec["random"], "seed": 10}}, cwd=tmp_path)
    assert other != lines
    with pytest.raises(InputError, match=r"spec\.command"):
        batch.sweep({**spec, "command": "doctor"}, cwd=tmp_path)
    with pytest.raises(InputError, match=r"spec\.images: expected a glob matching"):
        batch.sweep({**spec, "images": "*.jpg"}, cwd=tmp_path)
    with pytest.raises(InputError, match="spec: expected templates"):
        batch.sweep({**spec, "outputs": {"--out": "{nope}.png"}}, cwd=tmp_path)
    with pytest.raises(InputError, match=r"spec\.random\.ranges"):
        batch.sweep({**spec, "random": {"ranges": {"--water-amount": [2, 1]}}}, cwd=tmp_path)


def test_sweep_command_writes_a_job_file_that_runs(tmp_path, capsys):
    _scene(tmp_path)
    spec = {"command": "stains", "images": ["wall.png"], "args": ["--source", "4,4 60,6"],
            "grid": {"--seed": [0, 1]}, "outputs": {"--out": "sweep/{stem}_s{seed}.png"}}
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    cwd = os.getcwd()
    try:
        os.chdir(tmp_path)
        assert main(["batch", "--sweep", "spec.json", "jobs.txt"]) == 0
        first = (tmp_path / "jobs.txt").read_text()
        assert main(["batch", "--sweep", "spec.json", "jobs.txt"]) == 0
        assert (tmp_path / "jobs.txt").read_text() == first
        assert "wrote 2 jobs to jobs.txt" in capsys.readouterr().out
        assert main(["batch", "jobs.txt", "--workers", "1", "--quiet"]) == 0
        assert main(["stains", "wall.png", "--source", "4,4 60,6", "--seed", "1", "--out",
                     "alone.png", "--quiet"]) == 0
    finally:
        os.chdir(cwd)
    assert (tmp_path / "sweep/wall_s1.png").read_bytes() == (tmp_path / "alone.png").read_bytes()
    assert (tmp_path / "sweep/wall_s0.png").read_bytes() != (tmp_path / "alone.png").read_bytes()


def _busy(pid: int) -> bool:
    """Whether the process is using the CPU (a worker running a job, not waiting for one)."""
    def cpu() -> int:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return int(fields[11]) + int(fields[12])  # utime + stime, in clock ticks

    start = cpu()
    time.sleep(0.3)
    return cpu() > start


def test_a_worker_that_dies_fails_its_job_alone(tmp_path):
    import multiprocessing
    import threading

    _scene(tmp_path)
    rng = np.random.default_rng(4)
    save(tmp_path / "big.png", rng.uniform(0.3, 0.8, (600, 800, 3)).astype(np.float32))
    lines = [f"stains wall.png {SOURCE} --out 0.png",  # quick, then a long one, then quick
             "stains big.png --source '10,10 790,10' --water-amount 6000 --out 1.png",
             f"stains wall.png {SOURCE} --out 2.png"]
    result = {}
    thread = threading.Thread(target=lambda: result.update(
        outcomes=batch.run(lines, workers=1, cwd=tmp_path)))
    before = {p.pid for p in multiprocessing.active_children()}
    thread.start()
    deadline = time.monotonic() + 240
    while not (tmp_path / "0.png").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    pid = next(p.pid for p in multiprocessing.active_children() if p.pid not in before)
    while not _busy(pid) and time.monotonic() < deadline:  # on job 2 (job 1 is written)
        pass
    os.kill(pid, signal.SIGKILL)  # as the kernel's OOM killer would
    thread.join(240)
    outcomes = result["outcomes"]
    assert [o.status for o in outcomes] == ["done", "failed", "done"]
    assert outcomes[1].report_line() == ("line 2: the worker process running it exited with "
                                         "signal 9 (out of memory?)")
    assert sorted(p.name for p in tmp_path.glob("?.png")) == ["0.png", "2.png"]


def test_a_progress_callback_can_cancel_the_batch(tmp_path):
    from patina import Cancelled

    _scene(tmp_path)
    lines = [f"stains wall.png {SOURCE} --out {k}.png --seed {k}" for k in range(4)]
    seen = []

    def progress(fraction, message):
        seen.append(message)
        if fraction > 0:
            raise Cancelled

    with pytest.raises(Cancelled):
        batch.run(lines, workers=1, cwd=tmp_path, progress=progress)
    assert seen[:2] == ["0/4 jobs", "1/4 jobs"]
    assert sorted(p.name for p in tmp_path.iterdir() if p.name[0].isdigit()) == ["0.png"]
