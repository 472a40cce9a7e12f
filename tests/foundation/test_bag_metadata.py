"""Bag metadata (the drones' vehicle types of a flight): written by BagWriter, read back by our
reader and by the mcap library's own indexed reader (an independent implementation)."""

from __future__ import annotations

from mcap.reader import make_reader

from lingp_mpc_ros.bag import BagWriter, read_metadata


def test_metadata_round_trips_through_both_readers(tmp_path):
    path = tmp_path / "m.mcap"
    types = {"cf1": "cf2x", "cf2": "cf21_parrot"}
    with BagWriter(path) as bag:
        bag.add_metadata("vehicles", types)
        bag.write("/cf1/x", "std_msgs/msg/String", b"\x00\x01\x00\x00\x01\x00\x00\x00\x00", 1)
    assert read_metadata(path) == {"vehicles": types}
    with path.open("rb") as stream:
        seen = {m.name: dict(m.metadata) for m in make_reader(stream).iter_metadata()}
    assert seen == {"vehicles": types}


def test_a_bag_without_metadata_has_none(tmp_path):
    path = tmp_path / "empty.mcap"
    BagWriter(path).close()
    assert read_metadata(path) == {}
