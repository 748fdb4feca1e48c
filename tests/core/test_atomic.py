"""Atomic saves: old or new content only, mode kept, links, stale temporary files, errors."""

from __future__ import annotations

import errno
import os
import random
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from eqapp.core.motion import atomic
from eqapp.core.motion.atomic import atomic_write_bytes, read_regular_file, stale_temp_files

REPO = Path(__file__).resolve().parents[2]


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def _temps(folder: Path) -> list[str]:
    return sorted(n for n in os.listdir(folder) if n.endswith(".eqapp-tmp") or n.endswith(".tmp"))


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_replaces_the_content_and_leaves_no_temp(tmp_path):
    target = tmp_path / "a.bvh"
    target.write_bytes(b"old")
    atomic_write_bytes(target, b"new content")
    assert target.read_bytes() == b"new content"
    assert _temps(tmp_path) == []


@pytest.mark.parametrize("mode", [0o600, 0o640, 0o664, 0o755])
def test_keeps_the_old_files_mode(tmp_path, mode):
    target = tmp_path / "a.bvh"
    target.write_bytes(b"old")
    os.chmod(target, mode)
    atomic_write_bytes(target, b"new")
    assert _mode(target) == mode


def test_a_new_file_gets_the_umask_default(tmp_path):
    old = os.umask(0o022)
    try:
        atomic_write_bytes(tmp_path / "new.png", b"x")
        os.umask(0o027)
        atomic_write_bytes(tmp_path / "private.png", b"x")
    finally:
        os.umask(old)
    assert _mode(tmp_path / "new.png") == 0o644  # mkstemp's 0600 before
    assert _mode(tmp_path / "private.png") == 0o640


def test_writes_through_a_symlink(tmp_path):
    real = tmp_path / "real" / "clip.bvh"
    real.parent.mkdir()
    real.write_bytes(b"old")
    os.chmod(real, 0o640)
    link = tmp_path / "link.bvh"
    link.symlink_to(real)
    atomic_write_bytes(link, b"new")
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert real.read_bytes() == b"new" and _mode(real) == 0o640
    assert _temps(tmp_path) == [] and _temps(real.parent) == []


def test_a_hard_link_is_replaced_not_written_through(tmp_path):
    """The documented choice (module docstring): the other name keeps the old, complete file."""
    target = tmp_path / "a.bvh"
    target.write_bytes(b"old content")
    os.chmod(target, 0o640)
    other = tmp_path / "b.bvh"
    os.link(target, other)
    atomic_write_bytes(target, b"new")
    assert target.read_bytes() == b"new" and _mode(target) == 0o640
    assert other.read_bytes() == b"old content"
    assert os.stat(target).st_nlink == 1


def test_removes_stale_temps_of_the_same_target_only(tmp_path):
    target = tmp_path / "a.bvh"
    target.write_bytes(b"old")
    dead = _dead_pid()
    stale = tmp_path / f".a.bvh.{dead}.0123abcd.eqapp-tmp"
    stale.write_bytes(b"half")
    live = tmp_path / f".a.bvh.{os.getppid()}.0123abcd.eqapp-tmp"  # a running save elsewhere
    live.write_bytes(b"busy")
    other = tmp_path / f".b.bvh.{dead}.0123abcd.eqapp-tmp"
    other.write_bytes(b"another file's")
    assert stale_temp_files(target) == [stale]
    atomic_write_bytes(target, b"new")
    assert not stale.exists() and live.exists() and other.exists()


def test_a_missing_folder_names_the_target_not_a_temp(tmp_path):
    target = tmp_path / "nowhere" / "out.bvh"
    with pytest.raises(OSError) as info:
        atomic_write_bytes(target, b"x")
    assert info.value.filename == str(target) and info.value.errno == errno.ENOENT
    assert ".tmp" not in str(info.value) and "eqapp-tmp" not in str(info.value)


def test_a_full_disk_names_the_target_and_keeps_the_old_file(tmp_path, monkeypatch):
    target = tmp_path / "out.bvh"
    target.write_bytes(b"old")

    def full(fd, data):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(atomic.os, "write", full)
    with pytest.raises(OSError) as info:
        atomic_write_bytes(target, b"new")
    assert info.value.filename == str(target) and info.value.errno == errno.ENOSPC
    assert "No space left" in str(info.value)
    assert target.read_bytes() == b"old" and _temps(tmp_path) == []


def test_a_read_only_folder_names_the_target(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    (folder / "out.bvh").write_bytes(b"old")
    os.chmod(folder, 0o500)
    try:
        if os.access(folder, os.W_OK):  # root ignores modes; the errno path is the same
            return
        with pytest.raises(OSError) as info:
            atomic_write_bytes(folder / "out.bvh", b"new")
        assert info.value.filename == str(folder / "out.bvh")
    finally:
        os.chmod(folder, 0o700)


@pytest.mark.parametrize("kind", ["fifo", "folder", "device"])
def test_read_regular_file_refuses_before_reading(tmp_path, kind):
    path = {"fifo": tmp_path / "pipe", "folder": tmp_path, "device": Path("/dev/zero")}[kind]
    if kind == "fifo":
        os.mkfifo(path)
    start = time.monotonic()
    with pytest.raises(atomic.NotARegularFile, match=r"not a regular file|folder"):
        read_regular_file(path, 1 << 20)
    assert time.monotonic() - start < 5  # a FIFO opened blocking would wait for ever


def test_read_regular_file_size_cap(tmp_path):
    path = tmp_path / "big.bvh"
    path.write_bytes(b"x" * 2000)
    with pytest.raises(atomic.NotARegularFile, match="larger than"):
        read_regular_file(path, 1000)
    assert read_regular_file(path, 2000) == b"x" * 2000


_SAVER = """
import sys
from eqapp.core.motion.atomic import atomic_write_bytes
target, size = sys.argv[1], int(sys.argv[2])
contents = [bytes([65 + k]) * size for k in range(3)]
print("ready", flush=True)
k = 0
while True:
    atomic_write_bytes(target, contents[k % 3])
    k += 1
"""


def test_kill_during_saves_leaves_old_or_new_never_truncated(tmp_path):
    """SIGKILL a process saving a 4 MB file in a loop, at random moments; the file is always
    one complete version, and the next save removes the killed save's temporary file."""
    kills = int(os.environ.get("EQAPP_KILL_CASES", "8"))
    size = 4 * 1024**2
    target = tmp_path / "big.bvh"
    target.write_bytes(b"Z" * size)
    complete = {bytes([c]) * size for c in b"ABCZ"}
    rng = random.Random(13)
    truncated = orphans = left_by_kill = 0
    for _ in range(kills):
        child = subprocess.Popen(
            [sys.executable, "-c", _SAVER, str(target), str(size)],
            stdout=subprocess.PIPE,
            cwd=REPO,
        )
        assert child.stdout.readline() == b"ready\n"
        time.sleep(rng.uniform(0.0, 0.15))
        child.kill()
        child.wait()
        child.stdout.close()
        truncated += target.read_bytes() not in complete
        left_by_kill += len(_temps(tmp_path))  # kills that landed inside a save
        atomic_write_bytes(target, b"Z" * size)
        orphans += len(_temps(tmp_path))
    print(
        f"kills: {kills} ({left_by_kill} inside a save), truncated: {truncated}, "
        f"orphans after next save: {orphans}"
    )
    assert (truncated, orphans) == (0, 0)


def test_a_character_device_is_written_to_never_replaced():
    """``-o /dev/null`` discards the output; as root, a rename would have put a regular file
    in /dev/null's place."""
    atomic_write_bytes("/dev/null", b"discarded")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    assert not [n for n in os.listdir("/dev") if n.startswith(".null.")]


def test_a_folder_target_is_refused(tmp_path):
    with pytest.raises(OSError) as info:
        atomic_write_bytes(tmp_path, b"x")
    assert info.value.filename == str(tmp_path) and "folder" in str(info.value)


def test_a_pipe_is_written_to_never_replaced(tmp_path):
    """``eqapp apply r.json -o /dev/stdout | gzip``: /dev/stdout is a pipe."""
    read, write = os.pipe()
    try:
        atomic_write_bytes(f"/proc/self/fd/{write}", b"through the pipe")
        assert os.read(read, 100) == b"through the pipe"
    finally:
        os.close(read)
        os.close(write)
