"""The package as a user meets it: the Result API, shipped scenarios, figures, help and warnings."""

import subprocess
import sys
import tomllib

import numpy as np
from conftest import run_cli

import aerialmanip_cg as am
from aerialmanip_cg.export import RESULT_FILES, csv_header
from aerialmanip_cg.figures import FIGURE_STEMS


def test_load_scenario_from_a_name_a_string_and_a_dict(root):
    text = (root / "scenarios" / "default.toml").read_text()
    from_file = am.load_scenario(root / "scenarios" / "default.toml")
    for source in ("default", text, tomllib.loads(text)):
        s = am.load_scenario(source)
        assert s.plant.values() == from_file.plant.values() and s.gains == from_file.gains


def test_result_api(default, tmp_path):
    res = am.simulate(default, duration=2.0)
    assert len(repr(res)) < 200 and "completed" in repr(res)
    frame = res.to_dataframe()
    assert list(frame.columns) == csv_header() and len(frame) == res.t.size
    np.testing.assert_array_equal(frame.iloc[:, 0].to_numpy(), res.t)
    assert list(res.plot()) == list(FIGURE_STEMS)
    written = {p.name for p in res.save(tmp_path)}
    assert written == set(RESULT_FILES) | {f"{stem}.png" for stem in FIGURE_STEMS}
    assert np.load(tmp_path / "results.npz")["x"].shape == res.x.shape


def test_figures_do_not_switch_the_backend():
    code = (
        "import aerialmanip_cg.figures, aerialmanip_cg.campaign.figures, sys; print('matplotlib.pyplot' in sys.modules)"
    )
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout.strip() == "False"


def test_figure_formats_and_help(root, tmp_path, capsys):
    code, _, _ = run_cli(["simulate", "default", "--out", tmp_path, "--duration", "6", "--format", "svg"], capsys)
    assert code == 0 and {p.name for p in tmp_path.glob("*.svg")} == {f"{s}.svg" for s in FIGURE_STEMS}
    code, out, _ = run_cli(["simulate", "--help"], capsys)
    assert code == 0 and "(default: png)" in out and "exit status:" in out
    code, out, _ = run_cli(["--version"], capsys)
    assert code == 0 and out.strip() == f"aerialmanip-cg {am.__version__}"
    code, out, _ = run_cli(["scenarios"], capsys)
    assert code == 0 and "default" in out and "wind_and_model_error" in out


def test_warnings_for_an_unstable_step_and_a_short_run(root, tmp_path, capsys):
    big = tmp_path / "big.toml"
    big.write_text((root / "scenarios" / "default.toml").read_text().replace("step = 0.004 ", "step = 0.025 "))
    code, _, err = run_cli(["simulate", big, "--out", tmp_path / "o", "--no-plots"], capsys)
    assert "exceeds the largest stable RK4 step" in err
    code, _, err = run_cli(["simulate", "default", "--out", tmp_path / "o", "--no-plots", "--duration", "2"], capsys)
    assert code == 0 and "ends before its transient" in err
    code, _, err = run_cli(
        ["simulate", "default", "--out", tmp_path / "o", "--no-plots", "--duration", "2", "--quiet"], capsys
    )
    assert err == ""


def test_drawing_points_are_the_arm(default, rng):
    """The generated points the animation draws: links of lengths l1, l2, l3 from p + R p_b, ending
    at the model's end-effector (checked with the oracle's rotation)."""
    from oracle import Oracle, random_states, rotation

    from aerialmanip_cg.core import call
    from aerialmanip_cg.plant import plant_vector

    oracle = Oracle(default.plant)
    x = random_states(rng, 50, oracle.arm)
    (points, R), _ = call("drawing", 50, [x, plant_vector(default.plant)], n_checked=1)
    points = points.reshape(50, 4, 3)
    for xi, pts, Ri in zip(x, points, R, strict=True):
        np.testing.assert_allclose(Ri.reshape(3, 3).T, rotation(xi[3:6]), atol=1e-14)
        np.testing.assert_allclose(pts[0], xi[0:3] + rotation(xi[3:6]) @ default.plant.p_b, atol=1e-14)
        np.testing.assert_allclose(pts[3], oracle.end_effector(xi)[0], atol=1e-14)
        lengths = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        np.testing.assert_allclose(lengths, default.plant.l, rtol=1e-12)


def test_animate_a_scenario_and_a_results_folder(tmp_path, capsys):
    from PIL import Image

    code, _, err = run_cli(["simulate", "default", "--out", tmp_path / "run", "--duration", "1", "--no-plots"], capsys)
    assert code == 0, err
    code, _, err = run_cli(["animate", tmp_path / "run", "--out", tmp_path / "a.gif", "--fps", "10"], capsys)
    assert code == 0, err
    with Image.open(tmp_path / "a.gif") as im:
        assert im.n_frames == 11  # 1 s at 10 frames per second, both ends
    code, _, err = run_cli(["animate", tmp_path / "run", "--out", tmp_path / "a.avi"], capsys)
    assert code == 2 and ".gif or an .mp4" in err
    code, _, err = run_cli(["animate", tmp_path, "--out", tmp_path / "b.gif"], capsys)
    assert code == 2 and "cannot read the results file (No such file" in err
