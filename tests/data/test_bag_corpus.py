"""The generated bag corpus (split bags, service events, an unknown serialisation, LFS pointers, empty and truncated
bags): each gets a message that says what is actually wrong, and ``lad bag repair`` recovers what can be
recovered without ever losing an input."""

from __future__ import annotations

import shutil

import pytest
from tests.data import bag_corpus as corpus

from lad.apps.cli import main
from lad.core.errors import BagError
from lad.data.bag_reader import bag_info, read_demonstration
from lad.data.bag_repair import repair_bag


def _error(path) -> str:
    with pytest.raises(BagError) as caught:
        bag_info(path)
    return str(caught.value)


def _snapshot(directory):
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir())}


def test_a_split_bag_without_metadata_is_named_as_such_and_repair_keeps_every_file(tmp_path):
    bag = corpus.split_bag(tmp_path)
    messages = [m for f in sorted(bag.glob("*.mcap")) for m in _file_messages(tmp_path, f)]
    assert len(messages) == 120
    message = _error(bag)
    assert "no metadata.yaml" in message and "3 MCAP file(s) are complete" in message
    assert "corrupt" not in message and f"lad bag repair {bag}" in message
    report = repair_bag(bag)
    assert report.messages == 120 and report.files == 3 and report.dropped_bytes == 0
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "multiple_files.mcap"]
    assert corpus.chatter_messages(bag) == messages
    assert sorted(p.name for p in tmp_path.iterdir()) == ["multiple_files"]  # no staging or backup left


def _file_messages(tmp_path, mcap):
    """The messages of one MCAP file of a split bag, read by rosbags from a copy indexed on its own."""
    single = tmp_path / f"single-{mcap.stem}"
    single.mkdir()
    shutil.copy(mcap, single / mcap.name)
    repair_bag(single)
    out = corpus.chatter_messages(single)
    shutil.rmtree(single)
    return out


def test_repair_refuses_a_complete_lad_bag_and_leaves_it_as_it_was(bags, tmp_path, capsys):
    bag = tmp_path / "lap"
    shutil.copytree(bags[0], bag)
    before = _snapshot(bag)
    assert main(["bag", "repair", str(bag)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "nothing to repair" in err
    assert _snapshot(bag) == before
    custom = bag_info(bag).custom
    assert custom["lad.complete"] == "true" and {"lad.dt", "lad.finish_time", "lad.ticks"} <= set(custom)


def test_an_interrupted_lad_recording_is_repaired_under_its_own_name_and_marked_incomplete(bags, tmp_path):
    bag = corpus.truncated_bag(tmp_path, bags[0], 0.6)
    (bag / "notes.txt").write_text("driver tired after lap 3\n")
    message = _error(bag)
    assert "is truncated" in message and "without the MCAP footer" in message and "lad bag repair" in message
    report = repair_bag(bag)
    assert report.dropped_bytes > 0 and report.messages > 0
    assert sorted(p.name for p in bag.iterdir()) == ["lad-recording.yaml", "lap-1-cut.mcap", "metadata.yaml",
                                                     "notes.txt"]
    assert (bag / "notes.txt").read_text() == "driver tired after lap 3\n"
    custom = bag_info(bag).custom
    assert custom["lad.complete"] == "false" and custom["lad.course"] == "test" and "lad.repaired" in custom


def test_repair_to_out_leaves_the_input_untouched(bags, tmp_path):
    bag = corpus.truncated_bag(tmp_path, bags[0], 0.5)
    before = _snapshot(bag)
    out = tmp_path / "fixed"
    report = repair_bag(bag, out=out)
    assert report.path == out and (out / "fixed.mcap").exists() and _snapshot(bag) == before
    with pytest.raises(BagError, match="exists already"):
        repair_bag(bag, out=out)
    assert _snapshot(bag) == before


def test_service_event_channels_are_named_and_repair_gives_no_traceback(tmp_path, capsys):
    bag = corpus.service_event_bag(tmp_path)
    message = _error(bag)
    assert "service-event channels" in message and "/add_two_ints/_service_event" in message
    assert "corrupt" not in message and "lad bag repair" not in message
    assert main(["bag", "repair", str(bag)]) == 2
    assert "nothing to repair" in capsys.readouterr().err
    (bag / "metadata.yaml").unlink()  # a recording of service events cut off before it closed
    report = repair_bag(bag)
    assert report.topics == {"/chatter": 10, "/add_two_ints/_service_event": 10}
    topics = bag_info(bag).topics
    assert topics["/add_two_ints/_service_event"].msgtype == corpus.SERVICE_EVENT_TYPE


def test_an_unknown_serialization_format_is_named(tmp_path, capsys):
    bag = corpus.wrong_serialization_bag(tmp_path)
    message = _error(bag)
    assert "serialization format" in message and "'wrong_format'" in message and "/chatter" in message
    assert "corrupt" not in message and "repair" not in message
    assert main(["bag", "repair", str(bag)]) == 2
    assert "has no .mcap file to repair (it has .db3 files)" in capsys.readouterr().err


def test_git_lfs_pointers_are_named_and_never_repaired(bags, tmp_path):
    for path in (corpus.lfs_pointer_file(tmp_path), corpus.lfs_pointer_bag(tmp_path, bags[0])):
        message = _error(path)
        assert "Git LFS pointer" in message and "git lfs pull" in message
        assert "magic" not in message and "repair" not in message
        with pytest.raises(BagError, match="Git LFS pointer"):
            repair_bag(path)
    assert (tmp_path / "lap-1-lfs" / "metadata.yaml").exists()


def test_empty_files_and_bags(tmp_path):
    empty = corpus.empty_file(tmp_path)
    assert "is empty (0 bytes)" in _error(empty)
    with pytest.raises(BagError, match="is empty"):
        repair_bag(empty)
    bag = corpus.empty_bag(tmp_path)
    assert bag_info(bag).message_count == 0
    with pytest.raises(BagError, match="missing topic"):
        read_demonstration(bag)
    with pytest.raises(BagError, match="nothing to repair"):
        repair_bag(bag)


def test_a_bare_truncated_mcap_file_is_repaired_beside_it(bags, tmp_path):
    mcap = next(bags[0].glob("*.mcap"))
    cut = tmp_path / "lap.mcap"
    cut.write_bytes(mcap.read_bytes()[: mcap.stat().st_size * 9 // 10])
    assert "is truncated" in _error(cut)
    report = repair_bag(cut)
    assert report.path == tmp_path / "lap" and cut.exists()
    assert bag_info(report.path).topics["/scan"].count > 0
