"""``patina batch --scheduler``: a job file on a real Dask LocalCluster, the local pool's bytes."""

from __future__ import annotations

import logging
import os

from distributed import LocalCluster
from test_batch import SOURCE, _scene

from patina import batch
from patina.cli import main

LINES = [
    f"stains wall.png {SOURCE} --out {{out}}/s0.png --seed 0",
    f"stains brick.png {SOURCE} --out {{out}}/s1.png --deposits {{out}}/d1.png --seed 4",
    "weather wall.png --roi roi.png --least 10,10 --most 40,20 --out {out}/w.png",
    f"stains missing.png {SOURCE} --out {{out}}/s2.png",
]
FILES = ["s0.png", "s1.png", "d1.png", "w.png"]


def test_local_cluster_of_two_processes_writes_the_local_pools_bytes(tmp_path, capsys):
    _scene(tmp_path)
    for name in ("local", "dask"):
        (tmp_path / name).mkdir()
        (tmp_path / f"{name}.txt").write_text(
            "\n".join(line.format(out=name) for line in LINES) + "\n")
    local = batch.run((tmp_path / "local.txt").read_text().splitlines(), workers=2,
                      cwd=tmp_path)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, timeout=120,
                      dashboard_address=None, silence_logs=logging.CRITICAL) as cluster:
        assert len(cluster.workers) == 2
        cwd = os.getcwd()
        try:
            os.chdir(tmp_path)  # the CLI, as a user runs it, from the job file's folder
            status = main(["batch", "dask.txt", "--scheduler", cluster.scheduler_address])
        finally:
            os.chdir(cwd)
    assert status == 1  # the missing image fails alone
    captured = capsys.readouterr()
    assert "line 4: patina stains: error: image: expected an existing image file" in captured.err
    assert "4 jobs: 3 done, 0 skipped" in captured.out
    assert [o.status for o in local] == ["done", "done", "done", "failed"]
    for name in FILES:
        assert (tmp_path / "dask" / name).read_bytes() == (tmp_path / "local" / name).read_bytes()
    journal = batch.journal_path(tmp_path / "dask.txt").read_text().splitlines()
    assert len(journal) == 3  # the cluster's jobs resume like the pool's
