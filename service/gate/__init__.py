"""``brdfdiff check``: a regression gate for BRDF compression in CI.

Modules
-------
config
    Loading a ``brdfdiff.toml`` into a :class:`GateConfig` (re-exports the two below).
thresholds
    :class:`Rules`, the value names a rule may use, the ``metric=value`` syntax.
pairing
    :class:`PairSpec`, a pair's settings, glob pairing and :func:`single_pair`.
rules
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
cli
    The ``check`` subcommand.

The package imports lazily so that registering the subcommand stays cheap.
"""

__all__ = ["run_gate", "load_config", "single_pair", "Rules", "make_executor"]


def __getattr__(name):
    if name == "run_gate":
        from .runner import run_gate

        return run_gate
    if name in ("load_config", "single_pair", "Rules"):
        from . import config

        return getattr(config, name)
    if name == "make_executor":
        from .executor import make_executor

        return make_executor
    raise AttributeError(name)
