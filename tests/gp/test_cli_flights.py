"""Several flights, not files: ``lingp gp fit --flight ... --flight ...`` and ``samples_from_flights``.

Truths: the single-flight sample sets (each flight's rows must appear once, unchanged, in the
union: times are aligned within a flight only) and, for bad input, the files themselves.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from lingp_mpc_ros.cli import main
from lingp_mpc_ros.flightdata import load_flightdata_params
from lingp_mpc_ros.gp.training import samples_from_files, samples_from_flights


def _flight(ns, stem, ids):
    return [str(ns / stem.format(i)) for i in ids]


def test_two_flights_are_the_union_of_their_rows(real_data_dir):
    ns = real_data_dir / "neural-swarm"
    pair = _flight(ns, "dc19_random_walk_small_small_{}_04.csv", ("cf50", "cf51"))
    three = _flight(ns, "dc20_random_walk_sss_00_{}.csv", ("cf50", "cf51", "cf52"))
    params = load_flightdata_params()
    both = samples_from_flights([pair, three], params)
    alone = [samples_from_files(pair, params), samples_from_files(three, params)]
    assert len(both) == len(alone[0]) + len(alone[1])
    assert alone[0].d_m.shape[1] == 1 and alone[1].d_m.shape[1] == 2 and both.d_m.shape[1] == 2
    for part, label in zip(alone, ("dc19_random_walk_small_small_04", "dc20_random_walk_sss_00")):
        rows = both.select(both.flight == label)
        assert len(rows) == len(part)
        k = part.d_m.shape[1]
        np.testing.assert_array_equal(rows.d_m[:, :k], part.d_m)  # same drone ids, separate time axes
        np.testing.assert_array_equal(rows.f_a_n, part.f_a_n)
        assert np.all(np.isnan(rows.d_m[:, k:])) and set(rows.neighbour_name[:, k:].ravel()) <= {""}
    assert set(both.self_type) == {"cf21_stock"}


def test_cli_fit_on_two_pair_flights(real_data_dir, tmp_path, capsys):
    ns = real_data_dir / "neural-swarm"
    small = _flight(ns, "dc19_random_walk_small_small_{}_04.csv", ("cf50", "cf51"))
    mixed = _flight(ns, "dc19_random_walk_large_small_02_{}.csv", ("cf102", "cf50"))  # cf50 again: another flight
    out = tmp_path / "m.npz"
    capsys.readouterr()
    assert main(["gp", "fit", "--flight", *small, "--flight", *mixed, "--out", str(out), "--num-inducing", "15"]) == 0
    report = json.loads(capsys.readouterr().out)
    params = load_flightdata_params()
    assert report["samples"] == len(samples_from_files(small, params)) + len(samples_from_files(mixed, params))
    assert report["flights"] == ["dc19_random_walk_large_small_02", "dc19_random_walk_small_small_04"]
    assert out.exists()


def _shifted_copy(src, dst, shift_s):
    """The same log with every time shifted by ``shift_s``: a drone that flew at another time."""
    lines = src.read_text().splitlines()
    body = [f"{float(line.split(',', 1)[0]) + shift_s!r},{line.split(',', 1)[1]}" for line in lines[1:]]
    dst.write_text("\n".join([lines[0], *body]) + "\n")
    return dst


@pytest.mark.parametrize("case", ["no_overlap", "unknown_id", "twice"])
def test_bad_flights_one_line_nonzero_nothing_written(real_data_dir, tmp_path, capsys, case):
    ns = real_data_dir / "neural-swarm"
    cf50 = ns / "dc19_random_walk_small_small_cf50_04.csv"
    cf51 = ns / "dc19_random_walk_small_small_cf51_04.csv"
    if case == "no_overlap":
        late = _shifted_copy(cf51, tmp_path / "late_cf51.csv", 100.0)
        argv, expected = ["--flight", str(cf50), str(late)], ["do not overlap in time", cf50.name, late.name,
                                                              "[100.", "cf51"]
    elif case == "unknown_id":
        other = tmp_path / "dc19_random_walk_small_small_cf7_04.csv"
        other.write_bytes(cf51.read_bytes())
        argv, expected = ["--flight", str(cf50), str(other)], ["'cf7'", "vehicles.yaml"]
    else:
        argv, expected = ["--flight", str(cf50), str(cf51), "--flight", str(cf50), str(cf51)], \
            ["given twice", cf50.name, "flights 1 and 2"]
    out = tmp_path / "m.npz"
    capsys.readouterr()
    code = main(["gp", "fit", *argv, "--out", str(out)])
    err = capsys.readouterr().err
    assert code != 0 and not out.exists() and list(tmp_path.glob("*.npz")) == []
    assert len(err.strip().splitlines()) == 1, err
    for text in expected:
        assert text in err, (text, err)


def test_flight_labels_drop_drone_ids_but_keep_vehicle_types():
    from lingp_mpc_ros.gp.training import flight_label

    assert flight_label(["dc19_random_walk_small_small_cf50_04.csv", "x/dc19_random_walk_small_small_cf51_04.csv"]) \
        == "dc19_random_walk_small_small_04"
    assert flight_label(["dc20_random_walk_sss_00_cf52.csv"]) == "dc20_random_walk_sss_00"
    assert flight_label(["out/collect_cf2x_under_cf21_parrot.mcap"]) == "collect_cf2x_under_cf21_parrot"
