"""Vector layouts shared by the derivation, the generated C and the runtime.

The order of the state, input, disturbance and reference vectors is part of the project's
interface (docs/reference.md); the parameter vectors
(plant, gains, limits, reference, wind) are this project's and are emitted into the
generated header, from which the runtime reads them.
"""

STATE = (
    "p_x",
    "p_y",
    "p_z",
    "phi",
    "theta",
    "psi",
    "q1",
    "q2",
    "q3",
    "p_x_dot",
    "p_y_dot",
    "p_z_dot",
    "phi_dot",
    "theta_dot",
    "psi_dot",
    "q1_dot",
    "q2_dot",
    "q3_dot",
)
STATE_UNITS = ("m",) * 3 + ("rad",) * 6 + ("m/s",) * 3 + ("rad/s",) * 6

INPUT = ("tau_q1", "tau_q2", "tau_q3", "T", "tau_x", "tau_y", "tau_z")
INPUT_UNITS = ("N m",) * 3 + ("N",) + ("N m",) * 3

DISTURBANCE = ("d_x", "d_y", "d_z", "d_e_x", "d_e_y", "d_e_z", "d_omega_x", "d_omega_y", "d_omega_z")
DISTURBANCE_UNITS = ("N",) * 6 + ("N m",) * 3

REFERENCE = (
    "p_e_ref_x",
    "p_e_ref_y",
    "p_e_ref_z",
    "p_e_ref_dot_x",
    "p_e_ref_dot_y",
    "p_e_ref_dot_z",
    "p_e_ref_ddot_x",
    "p_e_ref_ddot_y",
    "p_e_ref_ddot_z",
    "p_ref_x",
    "p_ref_y",
    "p_ref_z",
    "psi_ref",
)
REFERENCE_UNITS = ("m",) * 3 + ("m/s",) * 3 + ("m/s^2",) * 3 + ("m",) * 3 + ("rad",)

AXES = ("x", "y", "z")
PLANT = ("M", "J_xx", "J_xy", "J_xz", "J_yy", "J_yz", "J_zz", "m", "p_b_x", "p_b_y", "p_b_z", "l1", "l2", "l3", "g")

# Actuator and guard limits: thrust range [0, T_max], set Q (5) bound K_Q, |v_c| lower bound (17).
LIMITS = ("T_max", "K_Q", "v_c_min")

# End-effector reference: nominal point plus N_SINES sinusoids per axis (amplitude, frequency, phase).
N_SINES = 2
REFERENCE_PARAMS = (
    ("p_e0_x", "p_e0_y", "p_e0_z")
    + tuple(f"{kind}_{axis}{k}" for axis in "xyz" for k in range(N_SINES) for kind in ("amp", "freq", "phase"))
    + ("p_ref_x", "p_ref_y", "p_ref_z", "psi_ref")
)

# Wind: intensity s(t) = s0 + s1 sin(2 pi f_s t), horizontal direction chi(t) = chi0 + chi1 sin(2 pi f_chi t),
# scaled by the force on the UAV, the force on the end-effector and the torque on the UAV.
# With air = 1 the disturbance is instead the drag of the air (docs/air.md): air_x, air_y, air_z is
# the air's velocity at the vehicle (m/s, inertial), held over each step; the driver writes it
# into the parameter vector every step from the run's air rows (the mean wind, the turbulence and
# the gusts, aerialmanip_cg/air.py), as it writes the measurement of [sensing].
PAPER_WIND = ("s0", "s1", "f_s", "chi0", "chi1", "f_chi", "force_uav", "force_ee", "torque")
HELD_AIR = ("air_x", "air_y", "air_z")
WIND = PAPER_WIND + ("air",) + HELD_AIR

# Drag ([plant.drag]): the rotors' drag per newton of thrust (1/(m/s)) and the body's quadratic
# drag (N s^2/m^2) per body axis, the end-effector's quadratic drag and that of each link at its
# centre of mass (N s^2/m^2, isotropic; the links' on the truth plant with [plant.links]).
LINK_DRAG = tuple(f"link_{i}" for i in (1, 2, 3))
DRAG = tuple(f"{kind}_{axis}" for kind in ("rotor", "body") for axis in AXES) + ("ee",) + LINK_DRAG

# Diagnostics of the controller at one state: p_e, its velocity, cond J, |v_c| (= T_c of (18)), theta_c.
DIAGNOSTICS = (
    "p_e_x",
    "p_e_y",
    "p_e_z",
    "p_e_dot_x",
    "p_e_dot_y",
    "p_e_dot_z",
    "cond_J",
    "v_c_norm",
    "phi_c",
    "theta_c",
    "psi_c",
)

# The simulated plant's effects that the controller does not model (docs/truth_plant.md).
# Links: mass m_i (kg), centre of mass c_i (m, from the link's proximal joint, in the link's frame)
# and inertia tensor about the centre of mass in the link's frame (kg m^2), links 1 to 3.
INERTIA = ("xx", "yy", "zz", "xy", "xz", "yz")
LINKS = (
    tuple(f"m_{i}" for i in (1, 2, 3))
    + tuple(f"c_{i}_{a}" for i in (1, 2, 3) for a in AXES)
    + tuple(f"I_{i}_{e}" for i in (1, 2, 3) for e in INERTIA)
)
# Rotors: enabled (1) or not (0, the plant takes (T, tau) as commanded), the azimuth of rotor 1
# (0 for the "+" layout, pi/4 for "x"), arm length (m), yaw torque per newton of thrust (m), the
# thrust range of one rotor (N) and the motors' first-order time constant (s).
N_ROTORS = 4
ROTORS = ("enabled", "azimuth", "arm_length", "torque_per_thrust", "f_min", "f_max", "time_constant")
# The simulated state of the truth plant: the state, then each rotor's thrust (N).
ROTOR_STATE = tuple(f"f_{k}" for k in range(1, N_ROTORS + 1))
TRUTH_STATE = STATE + ROTOR_STATE

# The closed-loop parameter vector, block by block: the true plant (what is simulated), the
# controller's model of it (what the law uses; equal to the plant unless a scenario says
# otherwise), limits, reference, wind, the truth plant's links and rotors (read by the
# truth-plant functions only), drag, then the gains, whose names and number are the controller's
# (derive/controllers/): last, so that every other block sits at the same offset for every
# controller. The generated header lists every entry but the gains by dotted name ("plant.M",
# "model.M", ...), from which the runtime packs the vector.
CLOSED_LOOP_BLOCKS = (
    ("plant", PLANT),
    ("model", PLANT),
    ("limits", LIMITS),
    ("reference_params", REFERENCE_PARAMS),
    ("wind", WIND),
    ("links", LINKS),
    ("rotors", ROTORS),
    ("drag", DRAG),
)
CLOSED_LOOP_PARAMS = tuple(f"{block}.{name}" for block, names in CLOSED_LOOP_BLOCKS for name in names)


def closed_loop_blocks(gains: tuple[str, ...]) -> tuple[tuple[str, tuple[str, ...]], ...]:
    """The blocks of a controller's closed-loop parameter vector: CLOSED_LOOP_BLOCKS, then its gains."""
    return CLOSED_LOOP_BLOCKS + (("gains", gains),)


# The most controller states and gains of a pair the core can load (a user's pair, built into the
# build cache): the drivers' buffers are sized by these, at least as large as any shipped pair's.
MAX_CONTROLLER_STATES = 12
MAX_GAINS = 64


# A pair built alone (the build cache's) comes in two pieces: "core", everything the paper's plant
# needs (simulate, the lane core, verdicts, figures), and "truth", the truth plant's links and
# rotors, built only when a scenario first flies it. A shipped pair has both in one.
PIECES = ("core", "truth")


def piece_of(function: str) -> str:
    """The piece a generated function belongs to."""
    return "truth" if function.startswith("truth_") or function in ("link_plant_rhs", "rotor_mixer") else "core"
