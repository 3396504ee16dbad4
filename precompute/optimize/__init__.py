"""The searches of the offline stage (HFM16 Sections 4 and 9): simulated annealing of surface
and scene parameters for direction coverage, one view or a stack of K views.

Modules, by concept:

* :mod:`~brdfdiff.precompute.optimize.space`: the search space of a family (:class:`Dim`,
  :class:`ParamSpace`, :func:`param_space`);
* :mod:`~brdfdiff.precompute.optimize.objectives`: the scores maximised (:data:`OBJECTIVES`);
* :mod:`~brdfdiff.precompute.optimize.evaluation`: one render task and its score
  (``Task``, :func:`evaluate`);
* :mod:`~brdfdiff.precompute.optimize.checkpoints`: the JSON a search writes and resumes from;
* :mod:`~brdfdiff.precompute.optimize.outputs`: where a search writes its results;
* :mod:`~brdfdiff.precompute.optimize.single_view`: the single-view search
  (:func:`optimize`, ``search_and_save``);
* :mod:`~brdfdiff.precompute.optimize.stack`: the K-view search (:func:`optimize_stack`,
  ``stack_search_and_save``).

Both searches run the one annealing loop of :mod:`brdfdiff.precompute.anneal`; their
executors are :mod:`brdfdiff.infra.executors`'.
"""

from .checkpoints import CHECKPOINT_VERSION
from .evaluation import evaluate
from .objectives import ISO_OBJECTIVES, OBJECTIVES
from .single_view import OptimizeConfig, OptimizeResult, optimize
from .space import Dim, ParamSpace, param_space
from .stack import StackConfig, StackResult, optimize_stack

__all__ = [
    "Dim",
    "ParamSpace",
    "param_space",
    "OBJECTIVES",
    "ISO_OBJECTIVES",
    "OptimizeConfig",
    "OptimizeResult",
    "evaluate",
    "optimize",
    "CHECKPOINT_VERSION",
    "StackConfig",
    "StackResult",
    "optimize_stack",
]
