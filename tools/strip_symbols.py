"""Remove the symbol tables of a virtual environment's compiled libraries and programs (what `make` runs after
each install; docs/benchmarks.md, "Install size").

Each ELF file under the venv is stripped with GNU ``strip --strip-unneeded`` into a copy, which replaces the file
only if every loadable segment of the copy is still page-aligned (``offset ≡ vaddr`` modulo the segment's
alignment). GNU strip re-lays out files that patchelf has edited (auditwheel's vendored ``*.libs``) so that the
dynamic linker refuses them ("ELF load command address/offset not page-aligned"); those keep their symbols.

A running program never reads ``.symtab``/``.strtab`` (the dynamic linker uses ``.dynsym``, which stays); a
debugger's or a crash handler's backtrace through a stripped library names its exported functions only.

    python tools/strip_symbols.py .venv [--strip strip]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

MIN_BYTES = 16 * 1024  # smaller files carry next to no symbols


def is_elf(path: Path) -> bool:
    with path.open("rb") as file:
        return file.read(4) == b"\x7fELF"


def segments_aligned(path: Path) -> bool:
    """Whether every ``LOAD`` segment of ``path`` has ``offset ≡ vaddr (mod align)`` (what ld.so requires)."""
    headers = subprocess.run(["readelf", "-lW", str(path)], capture_output=True, text=True)
    if headers.returncode != 0:
        return False
    loads = [line.split() for line in headers.stdout.splitlines() if line.split()[:1] == ["LOAD"]]
    return bool(loads) and all((int(f[2], 16) - int(f[1], 16)) % max(int(f[-1], 16), 1) == 0 for f in loads)


def strip_file(path: Path, strip: str) -> int:
    """Strip ``path`` in place if the result is sound; returns the bytes saved (0 if it was left as it was)."""
    stripped = path.with_name(path.name + ".lad-strip")
    try:
        done = subprocess.run([strip, "--strip-unneeded", "-o", str(stripped), str(path)], capture_output=True)
        if done.returncode != 0 or not segments_aligned(stripped):
            return 0
        saved = path.stat().st_size - stripped.stat().st_size
        if saved <= 0:
            return 0
        shutil.copymode(path, stripped)
        os.replace(stripped, path)
        return saved
    finally:
        stripped.unlink(missing_ok=True)


def candidates(venv: Path):
    for root, _, files in os.walk(venv):
        for name in files:
            path = Path(root, name)
            if path.is_symlink() or not path.is_file() or path.stat().st_size < MIN_BYTES:
                continue
            if (".so" in name or os.access(path, os.X_OK)) and is_elf(path):
                yield path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("venv", type=Path, help="the virtual environment, e.g. .venv")
    parser.add_argument("--strip", default="strip", help="GNU strip (default: strip on PATH)")
    args = parser.parse_args(argv)
    if not args.venv.is_dir():
        print(f"error: {args.venv}: no such directory (the venv to strip)", file=sys.stderr)
        return 2
    version = subprocess.run([args.strip, "--version"], capture_output=True, text=True) \
        if shutil.which(args.strip) else None
    if version is None or "GNU" not in version.stdout:
        print(f"not stripping {args.venv}: {args.strip!r} is not GNU strip (binutils); the libraries keep their "
              "symbol tables")
        return 0
    saved = kept = 0
    for path in candidates(args.venv):
        bytes_saved = strip_file(path, args.strip)
        saved += bytes_saved
        kept += bytes_saved == 0
    print(f"stripped the symbol tables of {args.venv}'s libraries: {saved / 2**20:.0f} MiB saved "
          f"({kept} files left as they were)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
