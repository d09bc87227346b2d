"""The transient OCP: the traverse OCP with the transient 3-DOF dynamics (``[model] type =
"transient"``), in modules of one job each:

* ``model``: scales, limits and the point function of one collocation point;
* ``mapped``: the point function mapped over the NLP with its own derivatives;
* ``warm_start``: quasi-steady trajectories as transient states, the transient model's
  quasi-equilibrium, the quasi-steady warm start;
* ``steady_check``: the fast infeasibility check of the steady turns along the quasi-steady
  optimum;
* ``transcription``: ``TransientCollocation``, the Radau transcription and its IPOPT solve;
* ``result``: the Result assembly and the 5x re-check.
"""

from .model import LIMIT_TEXT, OCP_NODES, limit_terms, model_nodes, point_function
from .result import build_transient_result, evaluate_transient
from .steady_check import check_steady_turns
from .transcription import TransientCollocation, objective_scaling
from .warm_start import states_from_quasi_steady, steady_states

__all__ = ["TransientCollocation", "OCP_NODES", "LIMIT_TEXT", "point_function", "limit_terms",
           "states_from_quasi_steady", "steady_states", "check_steady_turns",
           "evaluate_transient", "build_transient_result", "model_nodes", "objective_scaling"]
