"""
The evaluation harness behind ``python -m rcerrt_ros bench``.

The paper's Fig. 3 and execution robustness.

* :mod:`~rcerrt_ros.evaluation.trial`: one trial (plan once, execute the plan K times in pymunk);
* :mod:`~rcerrt_ros.evaluation.harness`: the trial grid, run in parallel processes with resume;
* :mod:`~rcerrt_ros.evaluation.results`: the CSV schema, reading and appending rows;
* :mod:`~rcerrt_ros.evaluation.statistics`: success rates, Wilson intervals, censored medians, the
  summary;
* :mod:`~rcerrt_ros.evaluation.progress`: the plain-text progress bar;
* :mod:`~rcerrt_ros.evaluation.plots`: the figures (needs matplotlib, imported only there).
"""

from rcerrt_ros.exceptions import RcerrtError


class BenchmarkError(RcerrtError):
    """
    The benchmark cannot run as asked.

    Bad option, unreadable or incompatible results file (exit code 2).
    """


__all__ = ['BenchmarkError']
