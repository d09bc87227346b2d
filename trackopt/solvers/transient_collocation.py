"""The transient OCP's transcription, ``TransientCollocation`` (the name ``trackopt.solve`` and the
public API import); the engine lives in ``trackopt.solvers.transient`` (model, warm start,
steady-turn check, transcription, result), see there."""

from .transient import (LIMIT_TEXT, OCP_NODES, TransientCollocation, build_transient_result,
                        evaluate_transient, limit_terms, model_nodes, point_function,
                        states_from_quasi_steady)

__all__ = ["TransientCollocation", "OCP_NODES", "LIMIT_TEXT", "point_function", "limit_terms",
           "states_from_quasi_steady", "evaluate_transient", "build_transient_result", "model_nodes"]
