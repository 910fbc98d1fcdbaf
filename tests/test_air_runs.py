"""Runs in the air ([wind] model = "dryden"), against formulas written out here: the disturbance
each step applied is the drag of the air at the recorded state; the air a run feels has the mean,
the gusts and the Dryden variance it was given; the lane core flies the same bits as the scalar
core; each campaign run draws its own turbulence, the same on every backend; and the scenario's
mistakes are refused by name, with exit status 2."""

import math
import re
from dataclasses import replace

import numpy as np
import pytest
from conftest import run_cli
from test_drag import hand_vehicle_drag, rotation

import aerialmanip_cg as am
from aerialmanip_cg import _core
from aerialmanip_cg.air import Gust
from aerialmanip_cg.campaign.engine import lane_cores
from aerialmanip_cg.runs import run_states
from aerialmanip_cg.simulation import METRICS, initial_state, metrics, plan, run_metrics
from aerialmanip_cg.uncertainty import parse_dispersions, with_noise_seed

CORES = lane_cores()
DRAG_TABLE = """[plant.drag]
rotor = [0.01, 0.01, 0.0]        # 1/(m/s) per newton of thrust, body axes
body = [0.02, 0.02, 0.04]        # N s^2/m^2, body axes
ee = 0.001                       # N s^2/m^2
"""


@pytest.fixture(scope="module")
def turbulence(root):
    return am.load_scenario(root / "scenarios" / "turbulence.toml")


def test_each_step_feels_the_drag_of_the_air_it_holds(turbulence):
    """The w of every recorded step is the drag formula of tests/test_drag.py at the recorded
    state, thrust and end-effector velocity, with the air recorded for that step: rotors and body
    per body axis, the end-effector isotropic, no torque."""
    res = am.simulate(turbulence, duration=3.0, output_every=1)
    assert res.status.ok, res.status
    drag = turbulence.drag
    for row in range(0, len(res.t), 5):
        x, u, w, air = res.x[row], res.u[row], res.w[row], res.air[row]
        d = hand_vehicle_drag(rotation(*x[3:6]), x[9:12], air, u[3], drag.rotor, drag.body)
        v_e = res.diagnostics[row, 3:6] - air
        np.testing.assert_allclose(w[0:3], d, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(w[3:6], -drag.ee * math.sqrt(v_e @ v_e) * v_e, rtol=1e-12, atol=1e-15)
        assert np.all(w[6:9] == 0.0)
    assert np.abs(res.w[:, 0:3]).max() > 0.1  # 2 m/s of mean wind and more


def test_a_vehicle_holding_still_in_a_steady_wind_feels_its_drag(turbulence):
    """No turbulence, no gusts, 3 m/s along x: in the first step the vehicle, level and at rest
    at hover thrust, feels the rotors' T k V and the body's c V^2 along x."""
    wind = replace(turbulence.wind, mean_speed=3.0, mean_direction=0.0, w20=None, altitude=None, gusts=())
    s = replace(turbulence, wind=wind, initial=replace(turbulence.initial, spread=np.zeros(18)))
    res = am.simulate(s, duration=0.1, output_every=1)
    T = res.u[0, 3]
    x = res.x[0]
    assert np.all(x[9:12] == 0.0) and abs(x[3]) + abs(x[4]) < 1e-12
    expected_x = -(T * 0.01 * (0.0 - 3.0)) + 0.02 * 9.0
    np.testing.assert_allclose(res.w[0, 0:3], [expected_x, 0.0, 0.0], rtol=1e-12, atol=1e-12)
    assert np.all(res.air == [3.0, 0.0, 0.0])


def test_the_air_of_a_run_has_its_mean_gusts_and_dryden_variance(turbulence):
    """A 400 s run with sigma = (1.0, 0.8, 0.5) m/s and L = 5 m at 5 m/s (tau = 1 s): the air less
    the mean and the gust, turned into (u, v, w) along the mean wind, has each variance within
    four standard errors of sigma^2, from its effective sample size (T / (2 tau) for u, the
    exponential autocorrelation's; about that for v, w)."""
    gust = Gust(50.0, 2.0, 3.0, 1.2)
    wind = replace(
        turbulence.wind, mean_speed=5.0, mean_direction=0.7, w20=None, altitude=None,
        sigma=np.array([1.0, 0.8, 0.5]), length=np.array([5.0, 5.0, 5.0]), gusts=(gust,),
    )  # fmt: skip
    s = replace(turbulence, wind=wind)
    rows = s.wind.rows(s.simulation.step, 100_001)
    t = np.arange(rows.shape[0]) * s.simulation.step
    phase = np.clip((t - 50.0) / 2.0, 0.0, 1.0)
    speed = np.where((t >= 50.0) & (t <= 52.0), 1.5 * (1 - np.cos(2 * np.pi * phase)), 0.0)
    turb = rows - 5.0 * np.array([math.cos(0.7), math.sin(0.7), 0.0])
    turb -= speed[:, None] * np.array([math.cos(1.2), math.sin(1.2), 0.0])
    c, sn = math.cos(0.7), math.sin(0.7)
    u, v, w = turb[:, 0] * c + turb[:, 1] * sn, -turb[:, 0] * sn + turb[:, 1] * c, turb[:, 2]
    n_eff = t[-1] / (2 * 1.0)
    for got, sigma in ((u, 1.0), (v, 0.8), (w, 0.5)):
        assert abs(got.var() - sigma**2) < 4 * sigma**2 * math.sqrt(2 / n_eff), (got.var(), sigma**2)
    # The run records exactly these rows (a run is reproducible from its seed).
    res = am.simulate(replace(s, simulation=replace(s.simulation, duration=2.0)), output_every=1)
    np.testing.assert_array_equal(res.air, rows[: res.t.size])


@pytest.mark.parametrize("lanes", sorted(CORES))
def test_the_lane_core_flies_the_air_as_the_scalar_core(turbulence, lanes):
    """Runs with their own turbulence seeds on the lane core: the scalar core's statuses, steps,
    counts and metrics, and the same final state to 1e-9 (the vector math rounds otherwise)."""
    runs = []
    for k in range(2 * lanes + 1):
        s = with_noise_seed(turbulence, 5, k)
        runs.append((s, s.initial.draw(k)))
    got = run_states(runs, lanes)
    expected = [run_metrics(plan(s), initial_state(s, x)) for s, x in runs]
    assert len({e["code"] for e in expected} | {e["step"] for e in expected}) > 2  # not all alike
    for a, b in zip(got, expected, strict=True):
        assert (a["code"], a["step"], a["thrust_saturated"], a["count"]) == (
            b["code"], b["step"], b["thrust_saturated"], b["count"],
        )  # fmt: skip
        ma, mb = metrics(a), metrics(b)
        for key in METRICS:
            assert (math.isnan(ma[key]) and math.isnan(mb[key])) or ma[key] == pytest.approx(mb[key], rel=1e-9), key


def test_the_paper_wind_ignores_the_held_air(default):
    """With the paper's wind the air entries of the parameter vector change nothing: a run whose
    driver is handed a strong air gives the bits of one without."""
    p = plan(default, 2.0)
    x0 = initial_state(default, default.initial.draw())
    air = np.full((p.config["n_steps"] + 1, 3), 7.0)
    a = run_metrics(p, x0.copy())
    b = run_metrics(p, x0.copy(), air=air)
    assert a == b
    with pytest.raises(ValueError, match="air must hold 501 rows of 3"):
        _core.simulate(p.rk4, p.rhs, p.config, p.params, x0.copy(), _core.start_state(0.0, 0.004), 0,
                       (None,) * 10, None, air[:10])  # fmt: skip


def test_turbulence_seeds_per_run_and_dispersions_of_the_air(turbulence):
    """Each run of a verdict draws its own turbulence (SeedSequence(seed, (run, 3))), the same for
    the same run; a gust's amplitude and the mean wind are dispersed by path."""
    a, b, a2 = (with_noise_seed(turbulence, 9, k) for k in (0, 1, 0))
    assert a.wind.seed == a2.wind.seed != b.wind.seed
    h = turbulence.simulation.step
    assert not np.array_equal(a.wind.rows(h, 100), b.wind.rows(h, 100))
    table = {
        "wind.gusts[1].amplitude": {"distribution": "uniform", "low": 2.0, "high": 3.0},
        "wind.mean_speed": {"distribution": "uniform", "low": 4.0, "high": 6.0},
        "plant.drag.body[2]": {"distribution": "uniform", "low": 0.0, "high": 0.1},
    }
    dispersions = parse_dispersions(table, turbulence, "[uncertainty]")
    s = am.uncertainty.apply(
        turbulence, dispersions,
        {"wind.gusts[1].amplitude": 2.5, "wind.mean_speed": 5.5, "plant.drag.body[2]": 0.07}, "a test",
    )  # fmt: skip
    assert s.wind.gusts[1].amplitude == 2.5 and s.wind.gusts[0] == turbulence.wind.gusts[0]
    assert s.wind.mean_speed == 5.5 and s.drag.body[2] == 0.07
    with pytest.raises(am.uncertainty.UncertaintyError, match=r"wind.gusts\[k\].start\|duration\|amplitude"):
        parse_dispersions({"wind.gusts[2].amplitude": {"distribution": "uniform", "low": 0, "high": 1}},
                          turbulence, "[uncertainty]")  # fmt: skip


def test_simulate_in_the_air_through_main(root, tmp_path, capsys):
    """`simulate scenarios/turbulence.toml --out DIR`: results.npz gains air (a row per output row)
    and the CSV its columns; the air figure is written."""
    code, out, err = run_cli(["simulate", root / "scenarios" / "turbulence.toml", "--out", tmp_path / "o",
                              "--duration", "6"], capsys)  # fmt: skip
    assert code == 0, err
    with np.load(tmp_path / "o" / "results.npz") as f:
        assert f["air"].shape == (f["t"].size, 3)
        assert np.all(np.linalg.norm(f["air"], axis=1) > 0.5)
    header = (tmp_path / "o" / "results.csv").read_text().splitlines()[0]
    assert header.endswith("air_x [m/s],air_y [m/s],air_z [m/s]")
    assert (tmp_path / "o" / "air.png").stat().st_size > 10_000


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ((DRAG_TABLE, ""), r"model = \"dryden\" needs \[plant.drag\]"),
        (('model = "dryden"', 's0 = 1.0\nmodel = "dryden"'), r"remove 's0'"),
        (("altitude = 10.0 ", "# altitude = 10.0 "), "a severity needs 'altitude'"),
        (("altitude = 10.0 ", "altitude = 900.0 "), "outside the low-altitude model"),
        (('severity = "light"', 'severity = "gale"'), "'severity' must be one of light, moderate, severe"),
        (('severity = "light"', 'severity = "light"\nsigma = [1.0, 1.0, 1.0]\nlength = [5.0, 5.0, 5.0]'), "not both"),
        (("mean_speed = 2.0 ", "mean_speed = 0.0 "), "needs mean_speed > 0"),
        (("duration = 1.5 ", "duration = 0.0 "), r"\[wind.gusts\[0\]\]: 'duration' must be positive"),
        (('model = "dryden"', 'model = "karman"'), "'model' must be one of paper, dryden"),
        (('integrator = "rk4"', 'integrator = "bs23"'), 'needs \\[simulation\\] integrator = "rk4"'),
    ],
)
def test_mistakes_in_the_air_are_refused_by_name(root, tmp_path, capsys, edit, message):
    text = (root / "scenarios" / "turbulence.toml").read_text()
    assert edit[0] in text
    path = tmp_path / "air.toml"
    path.write_text(text.replace(edit[0], edit[1], 1))
    code, out, err = run_cli(["simulate", path, "--out", tmp_path / "o"], capsys)
    assert code == 2 and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert re.search(message, err), err
    assert not (tmp_path / "o").exists()


def test_drag_without_the_air_is_refused(root, tmp_path, capsys):
    """[plant.drag] with the paper's wind would be silently still air: refused, naming the fix."""
    text = (root / "scenarios" / "default.toml").read_text()
    path = tmp_path / "d.toml"
    path.write_text(text.replace("g = 9.81\n", "g = 9.81\n[plant.drag]\nbody = [0.1, 0.1, 0.1]\n", 1))
    code, _, err = run_cli(["simulate", path], capsys)
    assert code == 2 and 'set [wind] model = "dryden"' in err


def test_the_truth_plant_feels_the_air_on_its_rotors_and_links(root):
    """truth.toml (links, rotors, sensing) in a 1 m/s mean wind: the vehicle's w is the drag
    formula with the rotors' actual thrust (the sum of their recorded thrusts, not the command),
    and the links' own drag (derive/plant.py link_drag, held to Pinocchio on random arms in
    tests/test_random_arms.py) changes the flight."""
    truth = am.load_scenario(root / "scenarios" / "truth.toml")
    wind = am.scenario.Wind(model="dryden", mean_speed=1.0, mean_direction=0.3)
    drag = am.scenario.Drag(rotor=np.array([0.01, 0.01, 0.0]), body=np.array([0.02, 0.02, 0.04]), ee=0.001,
                            links=np.array([0.0, 0.05, 0.05]))  # fmt: skip
    s = replace(truth, wind=wind, drag=drag)
    res = am.simulate(s, duration=3.0, output_every=1)
    assert res.status.ok, res.status
    thrust = res.rotors.sum(axis=1)
    assert np.abs(thrust - res.u[:, 3]).max() > 0.01  # the rotors lag: the two thrusts differ
    for row in range(0, len(res.t), 25):
        x, air = res.x[row], res.air[row]
        d = hand_vehicle_drag(rotation(*x[3:6]), x[9:12], air, thrust[row], drag.rotor, drag.body)
        np.testing.assert_allclose(res.w[row, 0:3], d, rtol=1e-12, atol=1e-13)
    still_links = am.simulate(replace(s, drag=replace(drag, links=np.zeros(3))), duration=3.0, output_every=1)
    assert np.abs(still_links.x[-1, 6:9] - res.x[-1, 6:9]).max() > 1e-6
    with pytest.raises(am.ScenarioError, match="needs \\[plant.links\\]"):
        replace(s, links=None)


def test_a_verdicts_failing_runs_replay_as_printed(turbulence, root, tmp_path, capsys):
    """The runs of a verdict on the lane core, each with its own turbulence, and the replay command
    a verdict prints for a failing one (`simulate --draw K --seed S`): the same stop, to the step."""
    from aerialmanip_cg.packing import draws
    from aerialmanip_cg.runs import run_outcomes, widest_lanes
    from aerialmanip_cg.uncertainty import uncertainty_of

    u = uncertainty_of(turbulence)
    out = run_outcomes(draws(u, 4, range(12)), u.requirements, lanes=widest_lanes(turbulence), workers=2)
    failing = [k for k in range(12) if out.status[k] != "completed"]
    assert failing and len(failing) < 12
    for k in failing[:2]:
        code, text, err = run_cli(["simulate", root / "scenarios" / "turbulence.toml", "--draw", k, "--seed", 4,
                                   "--no-plots", "--out", tmp_path / f"r{k}"], capsys)  # fmt: skip
        assert code == 1, err
        assert f"at t = {out.t_stop[k]:.4f} s" in text, (text, out.t_stop[k])


def test_a_turbulence_whose_filters_overflow_is_refused(root, tmp_path, capsys):
    """A length of 1e-300 m makes the forming filters' numbers overflow: refused before any run,
    naming the component, rather than flown as a NaN."""
    text = (root / "scenarios" / "turbulence.toml").read_text()
    text = text.replace('severity = "light"', 'sigma = [1.0, 1.0, 1.0]\nlength = [5.0, 1e-300, 5.0]\n# ')
    path = tmp_path / "tiny.toml"
    path.write_text(text.replace("altitude = 10.0 ", "# altitude = 10.0 "))
    code, _, err = run_cli(["simulate", path], capsys)
    assert code == 2 and "the v component's forming filter is not finite" in err, err
