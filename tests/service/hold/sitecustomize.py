"""Test hooks for the interrupt tests, loaded by every Python process of a test's session
(this folder is put on ``PYTHONPATH``: the command, its forkserver and its worker processes).

``BRDFDIFF_TEST_HOLD`` names what to hold, comma separated, each ``what=seconds``:

* ``build``: every table build (``tables build``, the table store) first sleeps;
* ``pair``: every pair of ``brdfdiff check`` first sleeps (in the gate's worker processes).

On entering a held step the hook creates ``$BRDFDIFF_TEST_MARKERS/<what>-<pid>``, so a test
knows that the command is in that step without guessing at timing.
"""

import os

_SPEC = os.environ.get("BRDFDIFF_TEST_HOLD", "")


def _install() -> None:
    import functools
    import time
    from pathlib import Path

    holds = {k: float(v) for k, v in (item.split("=") for item in _SPEC.split(",") if item)}

    def held(what, fn):
        @functools.wraps(fn)
        def wrapper(*args, **kwargs):
            Path(os.environ["BRDFDIFF_TEST_MARKERS"], f"{what}-{os.getpid()}").touch()
            time.sleep(holds[what])
            return fn(*args, **kwargs)

        return wrapper

    if "build" in holds:  # every table build goes through build_to_file
        import brdfdiff.precompute.build_file as build_file

        build_file.build_table = held("build", build_file.build_table)
    if "pair" in holds:
        import brdfdiff.gate.runner as runner

        runner.run_pair = held("pair", runner.run_pair)


if _SPEC:
    _install()
