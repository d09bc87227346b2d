"""Studies at scale: a base problem plus a grid, list or random sample over any of its
keys, solved case by case on every core or on a Dask cluster, with resumable results and reports.

``load_study(path)`` -> ``Study``; ``Study.cases()`` expands it; ``run_study(study, out_dir)`` solves
it (``trackopt sweep``); ``read_results(out_dir)`` and ``plot_study`` (``trackopt report``) read and
draw it. Dask is imported only when a study runs on it.
"""

from .spec import Case, Study, load_study, study_from_dict
from .runner import read_results, run_case, run_study

__all__ = ["Case", "Study", "load_study", "study_from_dict", "run_case", "run_study", "read_results"]
