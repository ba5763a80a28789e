"""An interrupted campaign leaves a manifest of the bags that are whole; running it again records only what is
missing and ends with the same bags and manifest entries as an uninterrupted run."""

from __future__ import annotations

import json

import pytest

from lad.core.errors import DatasetError
from lad.data.bag_reader import bag_info
from lad.data.recording import Campaign, run_campaign

CAMPAIGN = Campaign(courses=("test",), random_goals=2, sequences=2, laps=2, max_lap_time=2.0, seed=5)


class Interrupted(Exception):
    pass


def _entries(path):
    manifest = json.loads(path.read_text())
    return manifest, [{k: v for k, v in e.items()} for e in manifest["bags"]]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    return _entries(run_campaign(CAMPAIGN, tmp_path_factory.mktemp("whole") / "rec"))


def test_an_interrupted_campaign_resumes_where_it_stopped(tmp_path, uninterrupted, monkeypatch):
    out = tmp_path / "rec"

    def stop_after_first_cell(done, total):
        raise Interrupted

    with pytest.raises(Interrupted):
        run_campaign(CAMPAIGN, out, progress=stop_after_first_cell)
    manifest, entries = _entries(out / "manifest.json")
    assert manifest["complete"] is False and len(entries) == 2  # the first cell's two laps
    first = out / entries[0]["bag"]
    first_mcap = next(first.glob("*.mcap"))
    stamp = first_mcap.stat().st_mtime_ns
    # An interruption in the middle of the second cell left a partial bag of it, not in the manifest.
    partial = out / uninterrupted[1][2]["bag"]
    partial.mkdir(parents=True)
    (partial / "junk.mcap").write_bytes(b"\x89MCAP0\r\n")

    recorded = []
    import lad.data.bag_writer as bag_writer

    real = bag_writer.record_lap
    monkeypatch.setattr(bag_writer, "record_lap", lambda trace, b, path, **kw: recorded.append(path) or real(
        trace, b, path, **kw))
    manifest, entries = _entries(run_campaign(CAMPAIGN, out))
    assert manifest["complete"] is True
    assert [out / e["bag"] for e in uninterrupted[1][2:]] == recorded  # only the missing bags
    assert first_mcap.stat().st_mtime_ns == stamp
    assert entries == uninterrupted[1]
    assert not (partial / "junk.mcap").exists() and bag_info(partial).custom["lad.complete"] == "true"
    for e in entries:
        assert bag_info(out / e["bag"]).topics["/scan"].count == e["ticks"]


def test_a_finished_campaign_is_not_recorded_again_and_a_different_one_is_refused(tmp_path):
    out = tmp_path / "rec"
    small = Campaign(courses=("test",), random_goals=2, laps=1, max_lap_time=1.0)
    run_campaign(small, out)
    before = (out / "manifest.json").read_text()
    run_campaign(small, out)
    assert json.loads((out / "manifest.json").read_text())["bags"] == json.loads(before)["bags"]
    with pytest.raises(DatasetError, match="different campaign"):
        run_campaign(Campaign(courses=("test",), random_goals=2, laps=1, max_lap_time=1.0, seed=1), out)
    with pytest.raises(DatasetError, match="holds a campaign already"):
        run_campaign(small, out, resume=False)
