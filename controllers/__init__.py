"""Plain-numpy controllers for an active ankle-foot orthosis.

Nothing here imports MuJoCo or ``aafo_bench``: each controller is a small class with
``reset()`` and a step method, written so that it could be ported to the device.
"""

from controllers.eso import ExtendedStateObserver, bandwidth_gains, fal
from controllers.linear_plant import LinearAnklePlant
from controllers.mpc import CompiledMPCController, MPCController
from controllers.mpc_exact import ExactSolver
from controllers.mpc_problem import MPCProblem
from controllers.mpc_solver import PaperSolver, SolveResult
from controllers.pd import PDController
from controllers.torque_map import FourBarTorqueMap

__all__ = [
    "CompiledMPCController",
    "ExactSolver",
    "ExtendedStateObserver",
    "FourBarTorqueMap",
    "LinearAnklePlant",
    "MPCController",
    "MPCProblem",
    "PDController",
    "PaperSolver",
    "SolveResult",
    "bandwidth_gains",
    "fal",
]
