"""A full disk for a test: a small tmpfs mounted in a private mount namespace (``unshare --user --map-root-user
--mount``, no root needed), with commands run on it and what they left copied out before it goes away."""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

LAD = f"{shlex.quote(sys.executable)} -m lad.apps.cli"


def full_disk_available() -> bool:
    """Whether this machine lets an unprivileged process mount a tmpfs of its own."""
    if shutil.which("unshare") is None:
        return False
    probe = subprocess.run(["unshare", "-rm", "sh", "-c", "mount -t tmpfs -o size=64k lad-probe /mnt"],
                           capture_output=True, timeout=30)
    return probe.returncode == 0


needs_full_disk = pytest.mark.skipif(not full_disk_available(),
                                     reason="needs unshare and unprivileged mount namespaces for a small tmpfs")


def on_full_disk(tmp_path: Path, size: str, script: str, *, keep: str = "", timeout: float = 600) -> tuple[int, str]:
    """Run ``script`` (sh) with a ``size`` tmpfs mounted at ``$DISK`` (``tmp_path/disk``), then copy ``$DISK/keep``
    to ``tmp_path/kept`` (the tmpfs vanishes with the namespace); ``$LAD`` runs this checkout's CLI. Returns the
    script's exit status and its stderr."""
    disk = tmp_path / "disk"
    disk.mkdir()
    kept = tmp_path / "kept"
    copy = f"; status=$?; cp -a \"$DISK/{keep}\" {shlex.quote(str(kept))}; exit $status" if keep else ""
    body = f"mount -t tmpfs -o size={size} lad-full \"$DISK\" && {{ {script} ; }}{copy}"
    env = {**os.environ, "DISK": str(disk), "LAD": LAD}
    done = subprocess.run(["unshare", "-rm", "sh", "-c", body], capture_output=True, text=True, timeout=timeout,
                          env=env)
    return done.returncode, done.stderr
