"""Files we write: a failure at any byte leaves the previous file whole; permissions follow the umask."""

from __future__ import annotations

import errno
import os
import resource
import signal
import stat
from collections.abc import Callable
from pathlib import Path
from typing import IO

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive import _files


class _CrashError(Exception):
    pass


def _writer(data: bytes, fail_at: int | None) -> object:
    def write(handle: IO[bytes]) -> None:
        if fail_at is None:
            handle.write(data)
            return
        handle.write(data[:fail_at])
        handle.flush()
        raise _CrashError(f"failed after {fail_at} bytes")

    return write


@pytest.mark.parametrize("fail_at", [0, 1, 7, 4095, 4096, 9999])
def test_a_failure_at_any_byte_leaves_the_old_file(tmp_path: Path, fail_at: int) -> None:
    path = tmp_path / "bank.json"
    path.write_bytes(b"old content")
    with pytest.raises(_CrashError):
        _files.atomic_write(path, _writer(b"x" * 10_000, fail_at), "bank path")  # type: ignore[arg-type]
    assert path.read_bytes() == b"old content"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bank.json"]  # no temporary file left behind


def test_a_failed_fsync_leaves_the_old_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "run.npz"
    path.write_bytes(b"old")

    def broken(fd: int) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", broken)
    with pytest.raises(OSError, match="No space"):
        _files.atomic_write(path, _writer(b"new", None), "result path")  # type: ignore[arg-type]
    assert path.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.npz"]


def test_new_files_follow_the_umask(tmp_path: Path) -> None:
    old = os.umask(0o027)
    try:
        path = _files.atomic_write(tmp_path / "a.bank", _writer(b"{}", None), "bank path")  # type: ignore[arg-type]
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o640


def test_paths_are_checked_before_any_work(tmp_path: Path) -> None:
    with pytest.raises(pa.ConfigError, match="does not exist"):
        _files.check_writable(tmp_path / "missing" / "x.npz", "--out")
    with pytest.raises(pa.ConfigError, match="not a folder"):
        _files.check_writable(tmp_path, "--out")
    if os.geteuid() != 0:  # root may write anywhere
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        with pytest.raises(pa.ConfigError, match="not writable"):
            _files.check_writable(locked / "x.npz", "--out")


# ---------------------------------------------------------------- every file the library writes, by fault injection
# A forked child may not grow any file past ``limit`` bytes (RLIMIT_FSIZE): the kernel stops the write at that very
# byte, whatever code path writes it, with EFBIG (SIGXFSZ ignored) or by killing the child (SIGXFSZ, as a SIGKILL
# would at that byte). A save writing in place truncates the old file first and is caught at every byte.

def _limited(save: Callable[[], object], limit: int, *, kill: bool) -> int:
    """Run ``save()`` in a forked child whose files stop at ``limit`` bytes; its exit status (0 saved, 3 EFBIG)."""
    pid = os.fork()
    if pid == 0:  # pragma: no cover (the child)
        code = 1
        try:
            signal.signal(signal.SIGXFSZ, signal.SIG_DFL if kill else signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit, resource.RLIM_INFINITY))
            save()
            code = 0
        except OSError as error:
            code = 3 if error.errno == errno.EFBIG else 4
        finally:
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    return status


def _bank(k: float) -> pa.ModeBank:
    return pa.ModeBank.per_mode({"a": np.full(66, k), "b": np.linspace(-k, k, 66)})


def _result(k: float) -> pa.Result:
    t = np.linspace(0.0, 1.0, 301)
    q = np.column_stack([k * np.sin(3.0 * t), k * np.cos(5.0 * t)])
    zeros = np.zeros_like(q)
    return pa.Result(t=t, q=q, v=zeros, q_des=zeros, v_des=zeros, tau=q, mode=(t > 0.5).astype(np.int64),
                     theta_hat=np.zeros((t.size, 1, 2)), theta_true=np.zeros((2, 2)), V=t,
                     slot_of_mode=np.array([0, 0]), mode_names=["a", "b"], parameter_names=["p0", "p1"],
                     info=pa.RunInfo(name=f"run{k}"))


def _write_report(path: Path, k: float) -> None:
    from piecewise_adaptive.studies import _report  # noqa: PLC0415

    _report.write(path, f"# report {k}\n\n| mode | rms |\n| --- | --- |\n" + f"| a | {k} |\n" * 400)


def _table(k: float) -> pa.SweepTable:
    rows = [{"run": i, "mode": "ab"[i % 2], "rms_error": k * i / 7.0} for i in range(200)]
    return pa.SweepTable(["run", "mode", "rms_error"], rows)


# (file name, write version k to path, read path back as comparable data)
WRITERS = {
    "sweep table": ("table.csv", lambda p, k: _table(k).to_csv(p), lambda p: pa.SweepTable.from_csv(p).rows),
    "bank": ("b.bank", lambda p, k: _bank(k).save(p), lambda p: pa.ModeBank.load(p).estimates.tolist()),
    "result": ("run.npz", lambda p, k: _result(k).save(p), lambda p: pa.Result.load(p).q.tolist()),
    "report": ("REPORT.md", _write_report, lambda p: p.read_text()),
}


def _sizes(kind: str, tmp_path: Path) -> int:
    name, write, _ = WRITERS[kind]
    probe = tmp_path / "probe" / name
    probe.parent.mkdir()
    write(probe, 2.0)
    size = probe.stat().st_size
    probe.unlink()
    probe.parent.rmdir()
    return size


@pytest.mark.parametrize("kind", sorted(WRITERS))
@pytest.mark.slow
def test_a_write_stopped_at_any_byte_leaves_the_previous_file(kind: str, tmp_path: Path) -> None:
    name, write, read = WRITERS[kind]
    size = _sizes(kind, tmp_path)  # of version 2 (versions 1 and 2 have sizes within a few bytes)
    path = tmp_path / name
    write(path, 1.0)
    old, old_bytes = read(path), path.read_bytes()
    for limit in (0, 1, 100, size // 2, size - 1):
        status = _limited(lambda: write(path, 2.0), limit, kill=False)
        assert os.WIFEXITED(status), (limit, status)
        assert os.WEXITSTATUS(status) == 3, (limit, status)  # EFBIG reached the caller
        assert path.read_bytes() == old_bytes, limit
        assert sorted(p.name for p in tmp_path.iterdir()) == [name], limit  # no temporary file left behind
    assert read(path) == old
    # the control: with room for the whole file the same child saves version 2
    assert _limited(lambda: write(path, 2.0), size + 64, kill=False) == 0
    assert read(path) != old
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


@pytest.mark.parametrize("kind", sorted(WRITERS))
def test_a_writer_killed_at_a_chosen_byte_leaves_the_previous_file(kind: str, tmp_path: Path) -> None:
    name, write, read = WRITERS[kind]
    size = _sizes(kind, tmp_path)
    path = tmp_path / name
    write(path, 1.0)
    old = path.read_bytes()
    for limit in (1, size // 2):
        status = _limited(lambda: write(path, 2.0), limit, kill=True)
        assert os.WIFSIGNALED(status), (limit, status)
        assert os.WTERMSIG(status) == signal.SIGXFSZ, (limit, status)
        assert path.read_bytes() == old, limit
        # a killed process cannot clean up: what it leaves is a hidden temporary file, never the file itself
        left = [p for p in tmp_path.iterdir() if p.name != name]
        assert all(p.name.startswith(f".{name}.") and p.name.endswith(".tmp") for p in left), left
        for p in left:
            p.unlink()
    read(path)  # still loads


@pytest.mark.parametrize("kind", sorted(WRITERS))
def test_a_failed_fsync_of_a_save_leaves_the_previous_file(
    kind: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
) -> None:
    name, write, read = WRITERS[kind]
    path = tmp_path / name
    write(path, 1.0)
    old = path.read_bytes()

    def broken(fd: int) -> None:
        raise OSError(errno.EIO, "Input/output error")

    monkeypatch.setattr(os, "fsync", broken)
    with pytest.raises(OSError, match="Input/output"):
        write(path, 2.0)
    monkeypatch.undo()
    assert path.read_bytes() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]
    read(path)


def test_a_figure_write_stopped_part_way_leaves_the_previous_figure(tmp_path: Path) -> None:
    from matplotlib.figure import Figure  # noqa: PLC0415

    from piecewise_adaptive import plotting  # noqa: PLC0415

    path = tmp_path / "fig.png"
    fig = Figure(figsize=(3, 2))
    fig.subplots().plot([0.0, 1.0], [0.0, 1.0])
    plotting.save(fig, path)
    old = path.read_bytes()
    fig.axes[0].plot([0.0, 1.0], [1.0, 0.0])
    status = _limited(lambda: plotting.save(fig, path), len(old) // 2, kill=False)
    assert os.WIFEXITED(status)
    assert path.read_bytes() == old
