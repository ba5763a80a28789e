"""``lad bench memory`` measures a command's peak resident memory in a process of its own."""

from __future__ import annotations

import sys

from lad.apps.bench_cli import peak_rss


def test_peak_rss_sees_what_the_process_allocated():
    small = peak_rss([sys.executable, "-c", "pass"])
    large = peak_rss([sys.executable, "-c", "import numpy as np; a = np.ones(40_000_000); assert a.sum() > 0"])
    assert small[0] == 0 and large[0] == 0
    assert large[1] >= small[1] + 250  # [MB] 320 MB of ones were written
    failed = peak_rss([sys.executable, "-c", "raise SystemExit(3)"])
    assert failed[0] == 3
