"""HJ multi-time reachability: value, time-to-reach, policy and running costs.

The paper's Sec. III: the backward HJ-MTR value with obstacles (`solve_mtr`), its
unbiased time-to-reach map, the signed-distance target edge, the optimal-control policy
read from the value's gradient, the soft hazard running cost, and Zermelo's closed
form for checking. Imports only `strandrisk.fields`.
"""

from .policy import SolutionController, plan_from_solution, policy_thrust
from .reachability import SolverSettings, backward_reachable_tube, regrid_obstacles, solve_mtr
from .zermelo import zermelo_time_s

__all__ = [
    "SolutionController", "SolverSettings", "backward_reachable_tube", "plan_from_solution",
    "policy_thrust", "regrid_obstacles", "solve_mtr", "zermelo_time_s",
]
