"""Failing disks and signals: outputs checked up front, written all or nothing, umask modes."""

from __future__ import annotations

import errno
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from patina import InputError, image
from patina.cli import main
from patina.commands._common import Outputs

IS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0
CAN_MOUNT = IS_ROOT and sys.platform.startswith("linux") and shutil.which("unshare") \
    and subprocess.run(["unshare", "-m", "true"], capture_output=True).returncode == 0


@pytest.fixture
def wall(tmp_path):
    """A noisy 96 x 128 photo (its PNG does not compress below 30 kB)."""
    path = tmp_path / "wall.png"
    image.save(path, np.random.default_rng(0).random((96, 128, 3)).astype(np.float32))
    return path


def _stains(wall, *extra):
    return ["stains", str(wall), "--source", "10,10 110,10", "--water-amount", "20", "--quiet",
            *map(str, extra)]


def _one_error_line(capsys, command: str) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"patina {command}: error: "), err
    return err


@pytest.mark.parametrize(("extra", "match"), [
    (["--out", "{d}/missing/o.png"], "--out: expected a file in an existing folder"),
    (["--out", "{d}"], "--out: expected a file to write, not a folder"),
    (["--out", "{d}/o.png", "--layer", "{d}/wall.png/x.png"], "--layer: .* is not a folder"),
    (["--out", "{d}/o.png", "--deposits", "{d}/o.png"], "--deposits: expected a different path"),
    (["--out", "/proc/o.png"], "--out: expected a file in a writable folder"),
    (["--out", "{d}/o.png", "--paths", "{d}/o.png"], "--out: expected an output file that is "
     "not one of the inputs"),
])
def test_outputs_are_checked_before_the_image_is_read(tmp_path, wall, capsys, extra, match):
    # The image does not exist: the output error coming first shows nothing was read before it.
    args = [a.format(d=tmp_path) for a in extra]
    assert main(_stains(tmp_path / "absent.png", *args)) == 2
    err = _one_error_line(capsys, "stains")
    assert re.search(match, err), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["wall.png"]


def test_folder_options_are_checked(tmp_path, wall, capsys):
    assert main(["segment", str(tmp_path / "absent.png"), "--scribbles", str(wall), "--out",
                 str(tmp_path / "o.png"), "--masks-dir", str(wall)]) == 2
    assert "--masks-dir: expected a folder" in _one_error_line(capsys, "segment")
    assert main(["demo", "--out", str(wall), "--quiet"]) == 2
    assert "--out: expected a folder" in _one_error_line(capsys, "demo")


def test_a_failed_segment_creates_no_masks_dir(tmp_path, wall, capsys):
    masks = tmp_path / "masks" / "deep"
    assert main(["segment", str(wall), "--scribbles", str(wall), "--out",
                 str(tmp_path / "o.png"), "--masks-dir", str(masks), "--quiet"]) == 2
    assert "--scribbles: expected an RGBA layer" in _one_error_line(capsys, "segment")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["wall.png"]


def _fail_on_write(monkeypatch, call: int, exc: BaseException):
    """Make the ``call``-th fsync of patina.image raise ``exc`` (a full disk, an interrupt)."""
    calls = []
    real = os.fsync

    def fsync(fd):
        calls.append(fd)
        if len(calls) == call:
            raise exc
        real(fd)

    monkeypatch.setattr(image.os, "fsync", fsync)


@pytest.mark.parametrize("failing", [1, 3])
def test_several_outputs_are_all_or_nothing(tmp_path, wall, capsys, monkeypatch, failing):
    _fail_on_write(monkeypatch, failing, OSError(errno.ENOSPC, "No space left on device"))
    out, layer, deposits = (tmp_path / n for n in ("o.png", "l.png", "d.png"))
    assert main(_stains(wall, "--out", out, "--layer", layer, "--deposits", deposits)) == 2
    err = _one_error_line(capsys, "stains")
    named = {1: ("--out", out), 3: ("--layer", layer)}[failing]
    assert f"{named[0]}: expected a file that can be written, got '{named[1]}'" in err
    assert "No space left on device" in err and ".tmp" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["wall.png"]


def test_an_interrupt_while_writing_leaves_nothing(tmp_path, monkeypatch):
    _fail_on_write(monkeypatch, 2, KeyboardInterrupt("interrupted mid-write"))
    outputs = Outputs()
    outputs.file("--out", tmp_path / "a.png")
    outputs.folder("--masks-dir", tmp_path / "m" / "n")
    outputs.add("--out", np.zeros((4, 4), np.float32))
    outputs.add("--masks-dir", np.ones((4, 4), np.float32), name="mask_0.png")
    with pytest.raises(KeyboardInterrupt, match=r"^interrupted mid-write$"):
        outputs.commit()
    assert list(tmp_path.iterdir()) == []
    monkeypatch.undo()
    assert sorted(p.name for p in outputs.commit()) == ["a.png", "mask_0.png"]
    assert image.load(tmp_path / "m" / "n" / "mask_0.png").min() == 1.0


def test_an_interrupt_as_the_temporary_file_is_made_leaves_nothing(tmp_path, monkeypatch):
    """Ctrl-C just after the second output's temporary file was created, before the call
    that made it returned (a batch worker's SIGINT, seen once in CI): nothing is left."""
    real, calls = os.open, []

    def interrupted_open(path, flags, *args, **kwargs):
        fd = real(path, flags, *args, **kwargs)
        calls.append(path)
        if len(calls) == 2:
            os.close(fd)
            raise KeyboardInterrupt("interrupted in open")
        return fd

    monkeypatch.setattr(os, "open", interrupted_open)
    with pytest.raises(KeyboardInterrupt, match=r"^interrupted in open$"):
        image.write_files([(tmp_path / "a.png", b"a"), (tmp_path / "b.png", b"b")])
    assert len(calls) == 2 and list(tmp_path.iterdir()) == []


def test_api_save_failure_names_the_output_not_the_temporary_file(tmp_path, monkeypatch):
    _fail_on_write(monkeypatch, 1, OSError(errno.EROFS, "Read-only file system"))
    with pytest.raises(InputError, match=r"path: .*'[^']*o\.png' \(writing failed: Read-only"):
        image.save(tmp_path / "o.png", np.zeros((3, 3), np.float32))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(not CAN_MOUNT, reason="needs root and mount namespaces")
def test_read_only_folder_and_full_disk(tmp_path, wall):
    """Real mounts in a private namespace: a read-only bind mount and a 32 kB tmpfs."""
    ro, full = tmp_path / "ro", tmp_path / "full"
    ro.mkdir()
    full.mkdir()
    patina = [sys.executable, "-m", "patina"]
    script = textwrap.dedent(f"""
        mount --bind -o ro {ro} {ro} && mount -t tmpfs -o size=32k tmpfs {full} || exit 99
        {shlex.join(patina + _stains(wall, '--out', ro / 'o.png'))}; echo "ro=$?"
        {shlex.join(patina + _stains(wall, '--out', full / 'o.png', '--layer', full / 'l.png'))}
        echo "full=$?"; ls -A {full}; echo end
    """)
    run = subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, text=True)
    assert "ro=2" in run.stdout and "full=2" in run.stdout, run
    assert run.stdout.strip().endswith("full=2\nend"), run.stdout  # the tmpfs is left empty
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 2, lines
    assert lines[0].startswith("patina stains: error: --out: expected a file in a writable "
                               f"folder, got '{ro / 'o.png'}'") and "Read-only" in lines[0]
    assert "No space left on device" in lines[1] and ".tmp" not in lines[1]
    assert os.listdir(ro) == []


@pytest.mark.skipif(IS_ROOT, reason="root writes into read-only folders; see the mount test")
def test_unwritable_folder_by_permissions(tmp_path, wall, capsys):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o555)
    assert main(_stains(wall, "--out", locked / "o.png")) == 2
    assert "--out: expected a file in a writable folder" in _one_error_line(capsys, "stains")


@pytest.mark.parametrize(("umask", "mode"), [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_written_files_follow_the_umask(tmp_path, umask, mode):
    old = os.umask(umask)
    try:
        image.save(tmp_path / "a.png", np.zeros((2, 2), np.float32))
        outputs = Outputs()
        outputs.folder("--masks-dir", tmp_path / "masks")
        outputs.add("--masks-dir", np.zeros((2, 2), np.float32), name="m.png")
        outputs.commit()
    finally:
        os.umask(old)
    assert oct((tmp_path / "a.png").stat().st_mode & 0o777) == oct(mode)
    assert oct((tmp_path / "masks" / "m.png").stat().st_mode & 0o777) == oct(mode)
    (tmp_path / "a.png").chmod(0o640)
    image.save(tmp_path / "a.png", np.ones((2, 2), np.float32))  # overwriting keeps the mode
    assert oct((tmp_path / "a.png").stat().st_mode & 0o777) == oct(0o640)


def test_sigint_mid_run_leaves_no_file(tmp_path, wall):
    # The CLI in a child process, stopped by a real SIGINT once the method reports progress.
    code = textwrap.dedent("""
        import signal
        import sys
        import time
        from contextlib import contextmanager
        from patina import cli
        from patina.commands import _common

        # As in a terminal: a child of a background job starts with SIGINT ignored.
        signal.signal(signal.SIGINT, signal.default_int_handler)

        @contextmanager
        def announcing(args, description):
            def progress(fraction, message):
                if not progress.said:
                    progress.said = True
                    print("working", flush=True)
                    # Mid-run, wait for the signal: a loaded machine must not let the
                    # run finish before it arrives.
                    time.sleep(60)
            progress.said = False
            yield progress

        _common.progress_bar = announcing  # the command imports it when it runs
        sys.exit(cli.main(sys.argv[1:]))
    """)
    big = tmp_path / "big.png"
    image.save(big, np.random.default_rng(0).random((600, 800, 3)).astype(np.float32))
    args = ["stains", str(big), "--source", "10,10 790,10", "--water-amount", "10000",
            "--out", str(tmp_path / "o.png"), "--layer", str(tmp_path / "l.png")]
    child = subprocess.Popen([sys.executable, "-c", code, *args], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "working"
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=120)
    assert child.returncode == 130, err
    assert err.strip() == "patina stains: interrupted, nothing written"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.png", "wall.png"]
