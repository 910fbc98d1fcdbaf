"""Symbolic derivation and C generation for aerialmanip-cg.

Data flow: ``layout`` (vector layouts) -> ``kinematics`` and ``dynamics`` (SymPy,
the Lagrangian model) -> ``sympy_to_casadi`` -> ``saturation``, ``controller``,
``closed_loop`` (CasADi SX functions) -> ``c_emitter`` -> ``codegen`` (writes
``generated/``).
"""
