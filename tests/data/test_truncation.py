"""A bag cut off at any offset never yields a partial dataset: a clear error (and nothing on disk), or the
whole dataset; and ``repair_bag`` either recovers a readable prefix of the lap or says nothing survived."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lad.core.errors import BagError
from lad.data.bag_reader import read_demonstration
from lad.data.bag_repair import repair_bag
from lad.data.dataset import LadDataset, SplitRule, build_dataset

RULE = SplitRule(train=("test",))


@pytest.fixture(scope="module")
def intact(bags, tmp_path_factory):
    root = build_dataset([read_demonstration(bags[0])], tmp_path_factory.mktemp("intact") / "ds", splits=RULE)
    return LadDataset(root).frames()


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(fraction=st.floats(0.0, 1.0, exclude_max=True), keep_metadata=st.booleans())
def test_a_truncated_bag_never_yields_a_partial_dataset(bags, intact, fraction, keep_metadata):
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "lap"
        shutil.copytree(bags[0], bag)
        mcap = next(bag.glob("*.mcap"))
        data = mcap.read_bytes()
        mcap.write_bytes(data[:int(fraction * len(data))])
        if not keep_metadata:
            (bag / "metadata.yaml").unlink()
        out = Path(tmp) / "ds"
        try:
            build_dataset([lambda: read_demonstration(bag)], out, splits=RULE)
        except BagError as error:
            assert str(bag) in str(error)
            assert not out.exists() and not list(Path(tmp).glob(".ds*"))
        else:
            frames = LadDataset(out).frames()
            np.testing.assert_array_equal(frames["observation.scan"], intact["observation.scan"])
            return
        try:
            report = repair_bag(bag)
        except BagError as error:
            expected = ("no complete chunk", "not an MCAP", "cannot be repaired", "is empty")
            assert any(text in str(error) for text in expected)
            return
        assert report.messages > 0
        try:
            demo = read_demonstration(bag)
        except BagError as error:  # only the static messages survived: no scans yet
            assert "missing topic" in str(error) or "no messages" in str(error) or "no samples" in str(error)
            return
        assert demo.course == "test"
        root = build_dataset([demo], out, splits=RULE)
        frames = LadDataset(root).frames()
        n = len(frames["index"])
        assert 0 < n <= len(intact["index"])
        np.testing.assert_array_equal(frames["observation.scan"], intact["observation.scan"][:n])
        np.testing.assert_array_equal(frames["action"], intact["action"][:n])
