"""Scenario files: Tables 2-3 read verbatim, and every malformed case named clearly."""

import re

import numpy as np
import pytest

import aerialmanip_cg as am


def test_paper_scenario_holds_tables_2_and_3(paper):
    p, g = paper.plant, paper.gains
    assert (p.M, p.m, p.g) == (1.05, 0.1, 9.81)
    np.testing.assert_array_equal(p.J_uav, np.diag([0.82, 0.82, 1.64]))
    np.testing.assert_array_equal(p.p_b, [0.1, 0.1, 0.0])
    np.testing.assert_array_equal(p.l, [0.1, 0.2, 0.2])
    assert (g.k1_star, g.k2_star, g.lambda1_star, g.lambda2_star) == (1.0, 150.0, 5.0, 150.0)
    assert (g.eps_bar, g.eps, g.k_P, g.k_D) == (0.3, 0.1, 0.05, 40.0)


def edit(root, tmp_path, pattern, replacement, count=1):
    text = (root / "scenarios" / "paper.toml").read_text()
    new, n = re.subn(pattern, replacement, text, count=count, flags=re.M)
    assert n == count, f"pattern {pattern!r} not found"
    path = tmp_path / "s.toml"
    path.write_text(new)
    return path


@pytest.mark.parametrize(
    "pattern, replacement, message",
    [
        (r"^M = 1.05 .*$", "", r"\[plant\]: missing key 'M'"),
        (r"^m = 0.1 .*$", "m = 0.1\nmas = 2.0", r"\[plant\]: unknown key\(s\) 'mas'"),
        (r"^k_P = .*$", "k_P = 0.05\nk_p = 1.0", r"\[gains\]: unknown key\(s\) 'k_p'"),
        (r"^M = 1.05 .*$", 'M = "heavy"', r"\[plant\]: 'M' must be a number, got str"),
        (r"^M = 1.05 .*$", "M = true", r"\[plant\]: 'M' must be a number"),
        (r"^M = 1.05 .*$", "M = -1.05", r"\[plant\]: 'M' must be positive, got -1.05"),
        (r"^m = 0.1 .*$", "m = 0.0", r"\[plant\]: 'm' must be positive, got 0.0"),
        (r"^l = .*$", "l = [0.1, -0.2, 0.2]", r"\[plant\]: every entry of 'l' must be positive"),
        (r"^l = .*$", "l = [0.1, 0.2]", r"\[plant\]: 'l' must be a list of 3 numbers"),
        (r"^k2_star = .*$", "k2_star = -150.0", r"\[gains\]: 'k2_star' must be positive"),
        (r"^eps = .*$", "eps = 0", r"\[gains\]: 'eps' must be positive"),
        (
            r"^J_uav = .*$",
            "J_uav = [[0.82, 0.1, 0.0], [0.0, 0.82, 0.0], [0.0, 0.0, 1.64]]",
            r"\[plant\]: 'J_uav' must be symmetric",
        ),
        (
            r"^J_uav = .*$",
            "J_uav = [[0.82, 0.0, 0.0], [0.0, -0.82, 0.0], [0.0, 0.0, 1.64]]",
            r"\[plant\]: 'J_uav' must be positive definite",
        ),
        (r"^J_uav = .*$", "J_uav = [[0.82, 0.0], [0.0, 0.82]]", r"'J_uav' must be a 3x3 list of lists"),
        (r"^saturation = .*$", 'saturation = "tanh"', r"'saturation' must be one of quadratic, quintic"),
        (r"^K_Q = .*$", "K_Q = 0.5", r"'K_Q' bounds a ratio of singular values and must be >= 1"),
        (r"^axis = \"x\"$", 'axis = "w"', r"\[reference.sines\[0\]\]: 'axis' must be one of x, y, z"),
        (r"^\[wind\]$", "[wind]\nspeed = 3.0", r"\[wind\]: unknown key\(s\) 'speed'"),
        (r"^output_every = .*$", "output_every = 0", r"'output_every' must be at least 1"),
        (r"^\[limits\].*$", "[limitz]", r"missing key 'limits'"),
    ],
)
def test_malformed_scenarios_are_named(root, tmp_path, pattern, replacement, message):
    path = edit(root, tmp_path, pattern, replacement)
    with pytest.raises(am.ScenarioError, match=message) as info:
        am.load_scenario(path)
    assert str(path) in str(info.value)


def test_invalid_toml_and_missing_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[plant\nM = 1")
    with pytest.raises(am.ScenarioError, match="not valid TOML"):
        am.load_scenario(bad)
    with pytest.raises(am.ScenarioError, match="cannot read the scenario file"):
        am.load_scenario(tmp_path / "nope.toml")
