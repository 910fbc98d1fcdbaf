"""The truth plant (docs/truth_plant.md): massive links against an independent model, the energy
balance, the mixer against its own allocation, the motors' first-order response, and the
measurement's noise statistics and delay."""

import math
from dataclasses import replace

import numpy as np
import pytest
from oracle import Arm, random_states
from oracle_links import LinkOracle

import aerialmanip_cg as am
from aerialmanip_cg import simulation
from aerialmanip_cg.core import LAYOUTS, cached_pack, call, pack
from aerialmanip_cg.scenario import Links, Rotors, ScenarioError, Sensing
from aerialmanip_cg.summary import summarize

ROTORS = Rotors(arm_length=0.17, torque_per_thrust=0.016, f_max=8.0, time_constant=0.03)


def random_links(rng) -> Links:
    mass = rng.uniform(0.01, 0.08, 3)
    com = rng.uniform(0.1, 0.9, 3)
    # Principal moments of a box: (b^2 + c^2) m / 12 and cyclic, so they are a rigid body's.
    sides = rng.uniform(0.01, 0.2, (3, 3))
    inertia = np.array([[s[1] ** 2 + s[2] ** 2, s[2] ** 2 + s[0] ** 2, s[0] ** 2 + s[1] ** 2] for s in sides])
    return Links(mass=mass, com=com, inertia=inertia * mass[:, None] / 12)


def link_plant(x, u, w, plant, links):
    (x_dot,), bad = call(
        "link_plant_rhs", len(x), [x, u, w, cached_pack(plant, "plant"), pack("links", links.values(plant.l))]
    )
    assert bad < 0
    return x_dot


def inputs(rng, n):
    u = rng.uniform(-1, 1, (n, 7)) * [0.5, 0.5, 0.5, 0, 0.2, 0.2, 0.2] + [0, 0, 0, 15, 0, 0, 0]
    return u, rng.uniform(-1, 1, (n, 9))


def test_link_plant_with_massless_links_is_the_paper_model(default, rng):
    x = random_states(rng, 500, Arm(*default.plant.l, default.plant.p_b))
    u, w = inputs(rng, 500)
    got = link_plant(x, u, w, default.plant, Links(mass=np.zeros(3)))
    expected = am.plant_rhs(x, u, w, default.plant)
    assert np.abs(got - expected).max() <= 1e-12 * np.abs(expected).max()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_link_plant_agrees_with_an_independent_lagrangian(default, seed):
    """Kane's equations in the generated plant against Lagrange's equations by complex step."""
    rng = np.random.default_rng(seed)
    links = random_links(rng)
    plant = replace(default.plant, p_b=rng.uniform(-0.1, 0.1, 3), l=rng.uniform(0.08, 0.3, 3))
    oracle = LinkOracle(plant, links.mass, links.com, links.inertia)
    x = random_states(rng, 40, oracle.arm)
    u, w = inputs(rng, 40)
    got = link_plant(x, u, w, plant, links)
    np.testing.assert_array_equal(got[:, 0:9], x[:, 9:18])
    expected = np.array([oracle.accelerations(*row) for row in zip(x, u, w, strict=True)])
    rel = np.abs(got[:, 9:18] - expected) / np.maximum(np.abs(expected), 1.0)
    assert rel.max() < 1e-9, f"worst relative error {rel.max():.2e}"
    # The links matter: the paper's model differs from both by far more than the agreement.
    paper = am.plant_rhs(x, u, w, plant)[:, 9:18]
    assert (np.abs(paper - expected) / np.maximum(np.abs(expected), 1.0)).max() > 1e-3


def test_link_plant_energy_balance(default, rng):
    """dE/dt of the independent model's energy along the generated plant equals the input power."""
    links = random_links(rng)
    oracle = LinkOracle(default.plant, links.mass, links.com, links.inertia)
    x = random_states(rng, 60, oracle.arm)
    u, w = inputs(rng, 60)
    x_dot = link_plant(x, u, w, default.plant, links)
    for xi, xdi, ui, wi in zip(x, x_dot, u, w, strict=True):
        rate, power = oracle.energy_rate(xi, xdi), oracle.power(xi, ui, wi)
        assert abs(rate - power) <= 1e-9 * max(1.0, abs(power))


def test_link_plant_conserves_energy_in_free_motion(default, rng):
    """No inputs, no wind: RK4 on the generated plant keeps the energy, to RK4's fourth order."""
    links = random_links(rng)
    oracle = LinkOracle(default.plant, links.mass, links.com, links.inertia)
    x0 = random_states(rng, 1, oracle.arm)[0]
    zero_u, zero_w = np.zeros((1, 7)), np.zeros((1, 9))

    def drift(h, duration=0.5):
        x = x0.copy()
        f = lambda state: link_plant(state[None], zero_u, zero_w, default.plant, links)[0]  # noqa: E731
        for _ in range(round(duration / h)):
            k1 = f(x)
            k2 = f(x + h / 2 * k1)
            k3 = f(x + h / 2 * k2)
            k4 = f(x + h * k3)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return abs(oracle.energy(x) - oracle.energy(x0))

    coarse, fine = drift(4e-3), drift(2e-3)
    assert fine < 1e-7 * abs(oracle.energy(x0))
    assert coarse / fine > 10  # 2^4 = 16 for a fourth-order method


def allocation(rotors: Rotors) -> np.ndarray:
    """(T, tau) = B f, from the geometry alone: rotor k at azimuth a + k pi/2, spins + - + -."""
    a0 = {"+": 0.0, "x": math.pi / 4}[rotors.layout]
    B = np.empty((4, 4))
    for k in range(4):
        a = a0 + k * math.pi / 2
        position = rotors.arm_length * np.array([math.cos(a), math.sin(a), 0.0])
        torque = np.cross(position, [0.0, 0.0, 1.0])  # of a unit thrust along e3
        B[:, k] = [1.0, torque[0], torque[1], rotors.torque_per_thrust * (1 if k % 2 == 0 else -1)]
    return B


def mix(u, rotors):
    (command, saturated), _ = call("rotor_mixer", len(u), [u, pack("rotors", rotors.values())])
    return command, saturated[:, 0]


@pytest.mark.parametrize("layout", ["x", "+"])
def test_mixer_inverts_the_allocation_when_nothing_saturates(layout, rng):
    rotors = replace(ROTORS, layout=layout, f_max=100.0)
    u = np.zeros((300, 7))
    u[:, 3] = rng.uniform(10, 30, 300)
    u[:, 4:7] = rng.uniform(-1, 1, (300, 3)) * [0.3, 0.3, 0.03]  # inside the rotors' range
    command, saturated = mix(u, rotors)
    assert (saturated == 0).all()
    np.testing.assert_allclose(command @ allocation(rotors).T, u[:, 3:7], rtol=0, atol=1e-12)


def test_mixer_keeps_thrust_then_roll_pitch_then_yaw(rng):
    B = allocation(ROTORS)
    u = np.zeros((2000, 7))
    u[:, 3] = rng.uniform(0, 40, 2000)
    u[:, 4:7] = rng.uniform(-2, 2, (2000, 3)) * [1, 1, 0.3]
    command, saturated = mix(u, ROTORS)
    assert (command >= ROTORS.f_min - 1e-12).all() and (command <= ROTORS.f_max + 1e-12).all()
    achieved = command @ B.T
    inside = (u[:, 3] / 4 > ROTORS.f_min) & (u[:, 3] / 4 < ROTORS.f_max)
    np.testing.assert_allclose(achieved[inside, 0], u[inside, 3], atol=1e-9)  # thrust first
    # Roll-pitch torque: scaled, never turned, and never given up for yaw.
    rp, want = achieved[inside, 1:3], u[inside, 4:6]
    cross = rp[:, 0] * want[:, 1] - rp[:, 1] * want[:, 0]
    assert np.abs(cross).max() < 1e-9
    assert (np.einsum("ij,ij->i", rp, want) >= -1e-12).all()
    no_yaw = u.copy()
    no_yaw[:, 6] = 0
    np.testing.assert_allclose(achieved[:, 1:3], (mix(no_yaw, ROTORS)[0] @ B.T)[:, 1:3], atol=1e-9)
    # Yaw: same sign as asked, at most what was asked.
    assert (achieved[inside, 3] * u[inside, 6] >= -1e-12).all()
    assert (np.abs(achieved[inside, 3]) <= np.abs(u[inside, 6]) + 1e-9).all()
    changed = np.abs(achieved - u[:, 3:7]).max(axis=1) > 1e-9
    np.testing.assert_array_equal(saturated == 1, changed)


def sampled(scenario, **tables):
    return replace(scenario, simulation=replace(scenario.simulation, control="sampled"), **tables)


def test_rotor_thrust_follows_its_command_to_first_order(default):
    """With the command held over each step, f_(k+1) = c_k + (f_k - c_k) exp(-h / time_constant)."""
    res = am.simulate(sampled(default, rotors=ROTORS), duration=4.0, output_every=1)
    assert res.status.ok and res.rotors.shape == (res.t.size, 4)
    h, tau = default.simulation.step, ROTORS.time_constant
    f, c = res.rotors, res.rotor_commands
    exact = c[:-1] + (f[:-1] - c[:-1]) * math.exp(-h / tau)
    assert np.abs(f[1:] - exact).max() < 1e-6 * ROTORS.f_max  # RK4's error, (h / tau)^5 / 120
    assert np.abs(f[1:] - c[:-1]).max() > 1e-3  # the motors really lag
    # The plant flies on what the rotors give: their thrust sums to T only once they settle.
    lag = np.abs(f.sum(axis=1) - res.u[:, 3])
    assert lag.max() > 1e-3 and lag[-1] < lag.max()
    summary = summarize(res)
    assert summary["rotor_thrust_N"]["max"] == res.rotors.max(axis=0).tolist()


def test_rotor_wrench_reaches_the_plant(default, rng):
    """truth_plant_rhs = the paper's plant driven by B f (the test's own allocation)."""
    x = random_states(rng, 50, Arm(*default.plant.l, default.plant.p_b))
    f = rng.uniform(1, 6, (50, 4))
    u, w = inputs(rng, 50)
    (x_dot, command, _), _ = call(
        "truth_plant_rhs",
        50,
        [
            np.hstack([x, f]),
            u,
            w,
            cached_pack(default.plant, "plant"),
            pack("links", Links(mass=np.zeros(3)).values(default.plant.l)),
            pack("rotors", ROTORS.values()),
        ],
    )
    applied = np.hstack([u[:, 0:3], f @ allocation(ROTORS).T])
    expected = am.plant_rhs(x, applied, w, default.plant)
    np.testing.assert_allclose(x_dot[:, 0:18], expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(x_dot[:, 18:22], (command - f) / ROTORS.time_constant, rtol=1e-12, atol=1e-12)


STD = np.array([0.002] * 3 + [0.004] * 3 + [0.003] * 3 + [0.01] * 3 + [0.02] * 3 + [0.05] * 3)


def test_measurement_noise_has_the_asked_statistics(default):
    res = am.simulate(sampled(default, sensing=Sensing(noise_std=STD, seed=3)), output_every=1)
    assert res.status.ok
    noise = res.measured - res.x
    n = noise.shape[0]
    assert np.abs(noise.mean(axis=0) / STD).max() < 5 / math.sqrt(n)
    ratio = noise.std(axis=0) / STD
    assert np.abs(ratio - 1).max() < 5 * math.sqrt(1 / (2 * n))
    corr = np.corrcoef(noise.T) - np.eye(18)
    assert np.abs(corr).max() < 5 / math.sqrt(n)


@pytest.mark.parametrize("delay", [1, 3])
def test_measurement_is_delayed_by_whole_control_periods(default, delay):
    res = am.simulate(sampled(default, sensing=Sensing(delay=delay)), duration=2.0, output_every=1)
    np.testing.assert_array_equal(res.measured[delay:], res.x[:-delay])
    np.testing.assert_array_equal(res.measured[:delay], np.repeat(res.x[:1], delay, axis=0))


def test_perfect_sensing_is_the_sampled_paper_loop(default):
    s = sampled(default)
    plain = am.simulate(s)
    perfect = am.simulate(replace(s, sensing=Sensing()))
    np.testing.assert_allclose(perfect.x, plain.x, rtol=0, atol=1e-12)


def test_noise_is_reproducible_whatever_the_split(default, monkeypatch):
    s = sampled(default, sensing=Sensing(noise_std=STD, delay=2, seed=11))
    first = am.simulate(s)
    monkeypatch.setattr(simulation, "VISIT_BUDGET", 777)
    split = am.simulate(s)
    threaded = am.simulate([s, s], workers=2)
    for other in (split, *threaded):
        np.testing.assert_array_equal(other.x, first.x)
        np.testing.assert_array_equal(other.measured, first.measured)
    assert not np.array_equal(am.simulate(replace(s, sensing=replace(s.sensing, seed=12))).x, first.x)


@pytest.mark.parametrize(
    "change, message",
    [
        ({"sensing": Sensing()}, 'control = "sampled"'),
        ({"rotors": replace(ROTORS, time_constant=0.001)}, "shorter than the step"),
    ],
)
def test_truth_plant_refuses_what_it_cannot_simulate(default, change, message):
    with pytest.raises(ScenarioError, match=message):
        replace(default, **change)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: Links(mass=[0.1, -0.1, 0.1]), "non-negative"),
        (lambda: Links(mass=[0.1] * 3, com=[0.5, 1.5, 0.5]), r"\[0, 1\]"),
        (lambda: Links(mass=[0.1] * 3, inertia=[[1, 1, 3], [1, 1, 1], [1, 1, 1]]), "rigid body"),
        (lambda: Rotors(arm_length=0.2, torque_per_thrust=0.01, f_max=1.0, f_min=2.0, time_constant=0.1), "below"),
        (lambda: replace(ROTORS, layout="h"), "layout"),
        (lambda: Sensing(noise_std=[0.1] * 17), "noise_std"),
        (lambda: Sensing(delay=1.5), "integer"),
    ],
)
def test_truth_tables_check_their_values(make, message):
    with pytest.raises(ScenarioError, match=message):
        make()


def test_truth_tables_from_a_file(default):
    text = "\n".join(
        [
            'name = "truth"',
            "[plant]\nM = 1.05\nJ_uav = [[0.0082, 0, 0], [0, 0.0082, 0], [0, 0, 0.0164]]\nm = 0.1",
            "p_b = [0.1, 0.1, 0.0]\nl = [0.1, 0.2, 0.2]",
            "[plant.links]\nmass = [0.01, 0.01, 0.01]",
            "[gains]\nk1_star = 2.0\nk2_star = 40.0\nlambda1_star = 0.5\nlambda2_star = 2.0",
            "eps_bar = 0.15\neps = 0.25\nk_P = 5.0\nk_D = 0.1",
            "[limits]\nT_max = 30.0\nK_Q = 2.5",
            "[reference]\np_e0 = [0.29, 0.1, -0.01]",
            "[rotors]\nlayout = '+'\narm_length = 0.17\ntorque_per_thrust = 0.016\nf_max = 8.0\ntime_constant = 0.03",
            "[sensing]\nnoise_std = " + str([0.001] * 18) + "\ndelay = 1",
            "[initial]\nq = [0.0, -0.5, 2.0]",
            "[simulation]\nduration = 1.0\nstep = 0.004\ncontrol = 'sampled'",
        ]
    )
    s = am.load_scenario(text + "\n")
    assert s.links.com.tolist() == [0.5] * 3 and s.rotors.layout == "+" and s.sensing.delay == 1
    rods = s.links.moments(s.plant.l)  # uniform rods by default
    np.testing.assert_allclose(rods[1], [0.0, 0.01 * 0.2**2 / 12, 0.01 * 0.2**2 / 12])
    res = am.simulate(s)
    assert res.status.ok and res.rotors is not None and res.measured is not None
    frame = res.to_dataframe()
    assert "f_1 [N]" in frame.columns and "f_cmd_4 [N]" in frame.columns and "y_q3_dot [rad/s]" in frame.columns
    with pytest.raises(ScenarioError, match="unknown key"):
        am.load_scenario(text.replace("[plant.links]\n", "[plant.links]\nmas = 1\n") + "\n")
    with pytest.raises(ScenarioError, match="unknown key"):
        am.load_scenario(text + "\n[controller_model]\nlinks = 1\n")


def test_layouts_name_the_rotor_state():
    assert LAYOUTS["truth_state"] == LAYOUTS["state"] + LAYOUTS["rotor_state"]


TRUTH_CAMPAIGN = """
scenario = "truth.toml"
runs = 12
seed = 5
[dispersions]
"plant.links.mass[1]" = { distribution = "uniform", low = 0.0, high = 0.02 }
"rotors.time_constant" = { distribution = "uniform", low = 0.01, high = 0.05 }
"sensing.noise_std" = { distribution = "uniform", scale = [0.5, 2.0] }
"sensing.delay" = { distribution = "choice", values = [0, 1, 2] }
[failure]
ee_error_max = 0.08
"""


def _truth_campaign(root, folder, text=TRUTH_CAMPAIGN):
    scenario = (root / "scenarios" / "truth.toml").read_text()
    (folder / "truth.toml").write_text(
        scenario.replace("duration = 20.0", "duration = 2.0").replace("transient = 5.0", "transient = 0.5")
    )
    path = folder / "campaign.toml"
    path.write_text(text)
    return path


def test_campaigns_disperse_the_truth_plant(root, tmp_path):
    from aerialmanip_cg.campaign import load_campaign, replay, run_campaign
    from aerialmanip_cg.campaign.design import unit_design, values_of
    from aerialmanip_cg.campaign.engine import run_setup

    campaign = load_campaign(_truth_campaign(root, tmp_path))
    values = values_of(campaign, unit_design(campaign, 0, 2))
    (s0, _), (s1, _) = (run_setup(campaign, k, v) for k, v in enumerate(values))
    base = campaign.scenario
    assert s0.links.mass[1] == values[0]["plant.links.mass[1]"] and s0.links.mass[0] == base.links.mass[0]
    assert s0.rotors.time_constant == values[0]["rotors.time_constant"]
    np.testing.assert_allclose(s0.sensing.noise_std, base.sensing.noise_std * values[0]["sensing.noise_std"])
    assert s0.sensing.delay == values[0]["sensing.delay"] and isinstance(s0.sensing.delay, int)
    assert s0.sensing.seed != s1.sensing.seed  # each run its own noise
    result = run_campaign(campaign, workers=2, out=tmp_path / "out", figures=False)
    assert len(result.runs) == 12 and "rotor_saturation" in result.runs.columns
    row = result.runs.iloc[7]
    res = replay(tmp_path / "out", 7)
    assert res.measured is not None and res.rotors is not None
    for key, value in res.metrics.items():
        assert (math.isnan(value) and math.isnan(row[key])) or value == row[key], key


@pytest.mark.parametrize(
    "old, new, message",
    [
        (
            '"sensing.delay" = { distribution = "choice", values = [0, 1, 2] }',
            '"sensing.delay" = { distribution = "uniform", low = 0, high = 2 }',
            "whole numbers",
        ),
        ("values = [0, 1, 2]", "values = [0, 1.5]", "whole numbers"),
        ('"plant.links.mass[1]"', '"plant.links.masses[1]"', "no key 'masses'"),
        ('"rotors.time_constant"', '"rotors.layout"', "no key 'layout'"),
        ('"sensing.noise_std"', '"plant.links.inertia"', "write it out"),
    ],
)
def test_bad_truth_dispersions_are_named(root, tmp_path, old, new, message):
    from aerialmanip_cg.campaign import CampaignError, load_campaign

    with pytest.raises(CampaignError, match=message):
        load_campaign(_truth_campaign(root, tmp_path, TRUTH_CAMPAIGN.replace(old, new)))


def test_a_missing_truth_table_is_named(root, tmp_path):
    from aerialmanip_cg.campaign import CampaignError, load_campaign

    path = _truth_campaign(root, tmp_path)
    text = (tmp_path / "truth.toml").read_text()
    (tmp_path / "truth.toml").write_text(text[: text.index("[rotors]")] + text[text.index("[sensing]") :])
    with pytest.raises(CampaignError, match=r"no \[rotors\] table"):
        load_campaign(path)


def test_truth_scenario_is_the_default_plus_the_truth_plant(default, root):
    truth = am.load_scenario(root / "scenarios" / "truth.toml")
    paper = replace(truth, links=None, rotors=None, sensing=None)
    np.testing.assert_array_equal(simulation.closed_loop_params(paper), simulation.closed_loop_params(default))
    assert truth.simulation == replace(default.simulation, control="sampled") and truth.limits == default.limits
    for key in ("nominal", "spread", "seed"):
        np.testing.assert_array_equal(getattr(truth.initial, key), getattr(default.initial, key))


def test_closed_loop_vector_holds_each_table_by_name(root):
    truth = am.load_scenario(root / "scenarios" / "truth.toml")
    s = replace(truth, controller_model=replace(truth.plant, M=1.2))
    names = [f"{block}.{name}" for block, name in am.core.closed_loop_names(s.controller)]
    vector = dict(zip(names, simulation.closed_loop_params(s), strict=True))
    expected = {
        "plant.M": 1.05,
        "model.M": 1.2,
        "plant.J_zz": 0.0164,
        "gains.k_P": 5.0,
        "limits.K_Q": 2.5,
        "reference_params.p_e0_y": 0.1,
        "wind.force_ee": 0.02,
        "links.m_2": 0.01,
        "links.I_2_yy": 0.01 * 0.2**2 / 12,
        "rotors.azimuth": math.pi / 4,
        "rotors.time_constant": 0.03,
        "rotors.enabled": 1.0,
    }
    for name, value in expected.items():
        assert vector[name] == pytest.approx(value, rel=1e-15), name
    plain = dict(zip(names, simulation.closed_loop_params(replace(s, rotors=None)), strict=True))
    assert plain["rotors.enabled"] == 0.0 and plain["links.m_1"] == 0.01
