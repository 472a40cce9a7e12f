"""``lingp gp`` end to end: fit on the real pair, predict JSON, plot, and a clear error."""

import json

from lingp_mpc_ros.cli import main


def test_fit_predict_plot(real_data_dir, tmp_path, capsys):
    ns = real_data_dir / "neural-swarm"
    files = [str(ns / f"dc19_random_walk_small_small_{n}_04.csv") for n in ("cf50", "cf51")]
    out = tmp_path / "m.npz"
    assert main(["gp", "fit", "--data", *files, "--out", str(out), "--num-inducing", "15"]) == 0
    capsys.readouterr()
    pts = tmp_path / "p.csv"
    pts.write_text("dx,dy,dz\n0,0,0.3\n0.6,0,-0.3\n")
    assert main(["gp", "predict", str(out), "--points", str(pts)]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [set(r) for r in rows] == [{"mean_n", "std_n"}] * 2
    # directly below the neighbour: a clear downwash (< -5 g); far away: |f| < 2 g
    assert rows[0]["mean_n"] < -5 * 9.80665e-3 and abs(rows[1]["mean_n"]) < 2 * 9.80665e-3
    png = tmp_path / "f.png"
    assert main(["gp", "plot", str(out), "--out", str(png)]) == 0
    assert png.stat().st_size > 1000


def test_single_file_is_a_clear_error(real_data_dir, tmp_path, capsys):
    code = main(["gp", "fit", "--data", str(real_data_dir / "neural-swarm" / "dc19_random_walk_small_small_cf50_04.csv"),
                 "--out", str(tmp_path / "m.npz")])
    assert code == 2 and "at least two drones" in capsys.readouterr().err
