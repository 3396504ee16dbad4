"""``brdfdiff check``: a regression gate for BRDF compression in CI.

Modules
-------
config
    Loading a ``brdfdiff.toml`` into a :class:`GateConfig`.
thresholds
    :class:`Rules`, the value names a rule may use, the ``metric=value`` syntax.
pairing
    :class:`PairSpec`, a pair's settings, glob pairing and :func:`single_pair`.
checks
    Threshold, per-pixel (idiff-style) and baseline checks (the evaluation of :class:`Rules`).
baseline
    Baseline JSON files.
executor
    The execution seam: ``Executor.map(fn, tasks) -> results in task order`` (serial, process
    pool; a Dask executor plugs in here).
runner
    :func:`run_gate` and the worker function :func:`run_pair`.
reports
    Console, JSON, JUnit XML, Markdown, HTML and difference-map outputs.
The ``check`` subcommand itself is :mod:`brdfdiff.cli.check`.  The package imports lazily
so that registering the subcommand stays cheap.
"""

__all__ = ["run_gate", "load_config", "single_pair", "Rules", "make_executor"]


def __getattr__(name):
    # deferred (each branch): start-up time of the command line, which imports this package
    if name == "run_gate":
        from .runner import run_gate  # deferred: start-up time

        return run_gate
    if name in ("load_config", "single_pair"):
        from . import config  # deferred: start-up time

        return getattr(config, name)
    if name == "Rules":
        from .thresholds import Rules  # deferred: start-up time

        return Rules
    if name == "make_executor":
        from .executor import make_executor  # deferred: start-up time

        return make_executor
    raise AttributeError(name)
