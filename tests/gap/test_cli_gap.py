"""``lingp gap diagnose`` writes report.md, report.json (with the issue's keys) and plots; bad input exits 2."""

from __future__ import annotations

import json

from lingp_mpc_ros.cli import main


def test_diagnose_writes_report(real_data_dir, tmp_path):
    out = tmp_path / "gap"
    rc = main(["gap", "diagnose", "--real", str(real_data_dir / "nanobench" / "B3_figure8_slow_rep1.csv"),
               "--eval", str(real_data_dir / "nanobench" / "B2_circle_fast_rep1.csv"), "--out", str(out)])
    assert rc == 0
    report = json.loads((out / "report.json").read_text())
    for key in ("where", "ranking", "unexplained_fraction", "gap_before", "gap_after", "cross_flight"):
        assert key in report
    assert {"effect", "explained_fraction", "params"} <= set(report["ranking"][0])
    assert report["cross_flight"]["after_g"] < report["cross_flight"]["before_g"]  # fitted on B3, shrinks B2
    assert (out / "report.md").read_text().startswith("# Sim-to-real gap")
    assert (out / "residual_map.png").stat().st_size > 0 and (out / "before_after.png").stat().st_size > 0


def test_diagnose_bad_file_exits_2(tmp_path, capsys):
    bad = tmp_path / "x.csv"
    bad.write_text("a,b\n1,2\n")
    assert main(["gap", "diagnose", "--real", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "unknown CSV flight-log schema" in capsys.readouterr().err


def test_benchmark_cli_writes_the_summary_and_the_real_cross_flight_validation(real_data_dir, tmp_path, capsys):
    """``lingp gap benchmark`` with two short cases (one downwash, one without effect) and the real
    cross-flight validation on the NanoBench pair only (a directory holding just those two logs).

    Bounds: no false alarm on the no-effect case; fitted on one NanoBench flight, the effects shrink
    the other flight's residual RMS by at least 10 % (measured 19 % and 33 %: rotor drag and a constant
    offset carry over between flights of one vehicle).
    """
    real = tmp_path / "real" / "nanobench"
    real.mkdir(parents=True)
    for name in ("B2_circle_fast_rep1.csv", "B3_figure8_slow_rep1.csv"):
        (real / name).symlink_to(real_data_dir / "nanobench" / name)
    out = tmp_path / "bench"
    capsys.readouterr()
    assert main(["gap", "benchmark", "--cases", "2", "--swap-cases", "0", "--hover-cases", "0", "--duration", "10",
                 "--out", str(out),
                 "--real-dir", str(tmp_path / "real")]) == 0
    printed = json.loads(capsys.readouterr().out)
    summary = json.loads((out / "benchmark.json").read_text())
    assert printed["by_kind"] == summary["by_kind"]
    assert [c["kind"] for c in summary["cases"]] == ["single", "none"]
    assert summary["cases"][0]["hidden"] == ["downwash"]
    assert summary["no_effect_cases"] == 1 and summary["false_alarms"] == 0
    cross = summary["cross_flight_real"]
    assert sorted((c["fit_on"], c["eval_on"]) for c in cross) == [
        ("nanobench/B2_circle_fast_rep1.csv", "nanobench/B3_figure8_slow_rep1.csv"),
        ("nanobench/B3_figure8_slow_rep1.csv", "nanobench/B2_circle_fast_rep1.csv")]
    for c in cross:
        assert c["effects"] and c["after_g"] <= 0.9 * c["before_g"], c
    md = (out / "benchmark.md").read_text()
    assert md.startswith("# Gap-diagnosis benchmark") and "| single | 1 |" in md and "| none | 1 | 1 |" in md
    assert "Cross-flight validation on real data:" in md


def test_vehicle_option_types_the_log(real_data_dir, tmp_path, capsys):
    """``--vehicle cf50=cf21_parrot`` diagnoses the log as the 67 g Parrot-frame drone (mass, thrust
    polynomial and known motor lag of that type: 0.04 s in params/vehicles.yaml); a type the registry lacks, or a name no log carries, exits 2 naming it."""
    log = str(real_data_dir / "neural-swarm" / "dc20_takeoff_landing_small_00_cf50.csv")
    out = tmp_path / "gap"
    assert main(["gap", "diagnose", "--real", log, "--vehicle", "cf50=cf21_parrot", "--no-sim-rerun", "--no-plots",
                 "--out", str(out)]) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["vehicles"] == [{"drone": "cf50", "type": "cf21_parrot", "mass_kg": 0.067, "nominal_motor_lag_s": 0.04}]
    assert "simulator re-run off" in report["notes"][0]
    capsys.readouterr()
    assert main(["gap", "diagnose", "--real", log, "--vehicle", "cf50=cf99_nothing", "--out", str(out)]) == 2
    assert "cf99_nothing" in capsys.readouterr().err
    assert main(["gap", "diagnose", "--real", log, "--vehicle", "cf51=cf21_parrot", "--out", str(out)]) == 2
    assert "'cf51' names none of the logs" in capsys.readouterr().err
