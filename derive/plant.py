"""The plant x_dot = f(x, u, w, plant) in CasADi, from the Lagrangian model (SymPy)."""

import casadi as ca
import sympy as sp

from derive.dynamics import Kinematics, LagrangianModel, structured_accelerations
from derive.sympy_to_casadi import Translator


class BoundModel:
    """The symbolic model bound to CasADi symbols x, u, w and plant."""

    def __init__(self, model: LagrangianModel, x: ca.SX, u: ca.SX, w: ca.SX, plant: ca.SX):
        s = model.symbols
        bindings = {}
        for sym_vec, sx in ((s.x, x), (s.u, u), (s.w, w), (s.plant, plant)):
            bindings.update({sym_vec[i]: sx[i] for i in range(sym_vec.rows)})
        self.model = model
        self.tr = Translator(bindings)
        self.x, self.u, self.w, self.plant = x, u, w, plant

    def sx(self, e: sp.Matrix) -> ca.SX:
        return self.tr.matrix(e)

    def param(self, name: str) -> ca.SX:
        return self.tr.expr(self.model.symbols.param(name))

    @property
    def R(self) -> ca.SX:
        return self.sx(self.model.kinematics.R)

    @property
    def omega(self) -> ca.SX:
        """Body angular velocity, (4c)."""
        return ca.mtimes(self.sx(self.model.kinematics.Omega), self.x[12:15])

    @property
    def f_kin(self) -> ca.SX:
        return self.sx(self.model.arm.f_kin)

    @property
    def J(self) -> ca.SX:
        return self.sx(self.model.arm.J)

    @property
    def cond_J(self) -> ca.SX:
        """sigma_max(J) / sigma_min(J), the quantity bounded by K_Q in (5)."""
        arm = self.model.arm
        return self.tr.expr(arm.sigma_max) / self.tr.expr(arm.sigma_min)

    def p_e(self) -> ca.SX:
        """End-effector position (2)."""
        return self.x[0:3] + ca.mtimes(self.R, self.f_kin)

    def p_e_dot(self) -> ca.SX:
        """End-effector velocity (3): p_dot + R (omega x f_kin + J q_dot)."""
        local = ca.cross(self.omega, self.f_kin) + ca.mtimes(self.J, self.x[15:18])
        return self.x[9:12] + ca.mtimes(self.R, local)

    def kinematics(self) -> Kinematics:
        k = self.model.kinematics
        return Kinematics(**{name: self.sx(getattr(k, name)) for name in Kinematics.__dataclass_fields__})

    def rhs(self) -> ca.SX:
        """x_dot of the Lagrangian model, in the structured form of dynamics.py."""
        M, m, g = self.param("M"), self.param("m"), self.param("g")
        accel = structured_accelerations(self.kinematics(), self.x, self.u, self.w, M, m, g, ca.vertcat, ca.solve)
        return ca.vertcat(self.x[9:18], *accel)
