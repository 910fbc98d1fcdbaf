"""Symbolic derivation and C generation for aerialmanip-cg.

Data flow: ``layout`` (vector layouts) and ``arms`` (arms/*.toml) -> ``kinematics`` and
``dynamics`` (SymPy, the Lagrangian model of each arm) -> ``sympy_to_casadi`` -> ``saturation``, ``controller``,
``closed_loop`` (CasADi SX functions) -> ``c_emitter`` -> ``codegen`` (writes
``generated/``).
"""
