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


def _sss(real_data_dir):
    return [str(real_data_dir / "neural-swarm" / f"dc20_random_walk_sss_00_cf{n}.csv") for n in (50, 51, 52)]


def test_swarm_fit_predict_with_named_neighbours_and_plot(real_data_dir, tmp_path, capsys):
    out = tmp_path / "s.npz"
    assert main(["gp", "fit", "--flight", *_sss(real_data_dir), "--out", str(out)]) == 0
    fit = json.loads(capsys.readouterr().out)
    assert [(c["receiver_type"], c["source_type"]) for c in fit["components"]] == [("cf21_stock", "cf21_stock")]
    assert fit["components"][0]["neighbour_slots"] > fit["components"][0]["rows"] > 0  # rows with two neighbours
    pts = tmp_path / "p.csv"
    pts.write_text("self,neighbour_1,dx_1,dy_1,dz_1,neighbour_2,dx_2,dy_2,dz_2\n"
                   "cf50,cf51,0,0,0.3,,,,\n"
                   "cf50,cf52,0.02,0,0.15,nan,nan,nan,nan\n"
                   "cf50,cf51,0,0,0.3,cf52,0.02,0,0.15\n"
                   "cf52,,,,,,,,\n")
    assert main(["gp", "predict", str(out), "--points", str(pts)]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [set(r) for r in rows] == [{"mean_n", "std_n"}] * 4
    # the model is a sum over neighbours (to round-off), and no neighbour is no force
    assert abs(rows[2]["mean_n"] - rows[0]["mean_n"] - rows[1]["mean_n"]) < 1e-12
    assert rows[3] == {"mean_n": 0.0, "std_n": 0.0}
    assert rows[0]["mean_n"] < -2 * 9.80665e-3  # 30 cm below a neighbour: a downwash
    png = tmp_path / "f.png"
    assert main(["gp", "plot", str(out), "--out", str(png)]) == 0
    assert json.loads(capsys.readouterr().out)["panels"] == [["cf21_stock", "cf21_stock"]] and png.stat().st_size > 1000
    # a large neighbour: this model has no such pair
    pts.write_text("self,neighbour_1,dx_1,dy_1,dz_1\ncf50,cf101,0,0,0.3\n")
    assert main(["gp", "predict", str(out), "--points", str(pts)]) == 2
    err = capsys.readouterr().err
    assert "source type 'cf21_parrot'" in err and err.count("\n") == 1


def test_inconsistent_neighbour_columns_are_one_clear_line(tmp_path, capsys):
    import numpy as np

    from lingp_mpc_ros.gp import RationalQuadratic, build_model

    x = np.random.default_rng(0).uniform(-0.2, 0.2, (20, 3))
    model = build_model(RationalQuadratic(1e-4, [0.1, 0.1, 0.2], 1.0), 1e-6, x, np.zeros(20), None, 1e-8)
    path = model.save(tmp_path / "m.npz")
    pts = tmp_path / "p.csv"
    cases = {
        "self,neighbour_1,dx_1,dy_1,dz_1,neighbour_2,dx_2,dz_2\ncf50,cf51,0,0,0.3,,,\n": "not ['dy_2']",
        "self,neighbour_1,dx_1,dy_1,dz_1\ncf50,cf51,0,nan,0.3\n": "neighbour 1 is incomplete",
        "self,neighbour_1,dx_1,dy_1,dz_1\ncf50,,0,0,0.3\n": "neighbour 1 is incomplete",
        "neighbour_1,dx_1,dy_1,dz_1\ncf51,0,0,0.3\n": "without a 'self' column",
        "dx,dy,dz,dx_1,dy_1,dz_1\n0,0,0,0,0,0\n": "use one layout",
        "self,neighbour_1,dx_1,dy_1,dz_1\ncf50,cf51,0,zero,0.3\n": "'zero' is not a number",
        "self,neighbour_1,dx_1,dy_1,dz_1\ncf50,cf999,0,0,0.3\n": "cf999",
    }
    for text, message in cases.items():
        pts.write_text(text)
        assert main(["gp", "predict", str(path), "--points", str(pts)]) == 2, text
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, (text, err)
    pts.write_text("dx,dy,dz\n0,0,0.3\n")  # the one-neighbour layout on a pair model still works
    assert main(["gp", "predict", str(path), "--points", str(pts)]) == 0
