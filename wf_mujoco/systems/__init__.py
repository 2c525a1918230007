"""Simplified models ``ẋ = f(x, u)`` (eqs. (2)–(4)) and their discrete-time versions.

Build one by name with :func:`make` (``make("dubins", phi_max=0.6)``); :func:`names`
lists the registered ones. Every system shares the :class:`System` interface: batched
numpy ``f``, the same ``f`` as a CasADi Function, Jacobians, ``step`` (exact or RK4),
bounds, the finite action set ``U_d`` and angle wrapping.
"""

from __future__ import annotations

from wf_mujoco.systems.base import CASADI_OPS, NUMPY_OPS, Ops, System, wrap_angle
from wf_mujoco.systems.diff_drive import DifferentialDrive
from wf_mujoco.systems.double_integrator import DoubleIntegrator
from wf_mujoco.systems.lander import Lander
from wf_mujoco.systems.registry import make, names, parameters, register
from wf_mujoco.systems.simple_car import DubinsCar, ReedsSheppCar, SimpleCar
from wf_mujoco.systems.trailers import CarTrailers

__all__ = [
    "CASADI_OPS",
    "NUMPY_OPS",
    "CarTrailers",
    "DifferentialDrive",
    "DoubleIntegrator",
    "DubinsCar",
    "Lander",
    "Ops",
    "ReedsSheppCar",
    "SimpleCar",
    "System",
    "make",
    "names",
    "parameters",
    "register",
    "wrap_angle",
]
