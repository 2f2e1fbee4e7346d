import functools
import json
import os

import runcache

# Headless by default: rendering tests pick osmesa unless told otherwise.
os.environ.setdefault("MUJOCO_GL", "osmesa")


def pytest_configure(config):
    """The controller (or a run without xdist) starts this run's folder of the run cache,
    before xdist starts the workers, which find it named in their environment."""
    if not hasattr(config, "workerinput"):
        runcache.start_run()


def pytest_unconfigure(config):
    """The controller deletes its run's folder: no results are kept past the run."""
    if not hasattr(config, "workerinput"):
        runcache.end_run()


def cached_run(name: str, overrides: dict, variant: str | None = None):
    """The SimResult of a built-in scenario's whole run, from the on-disk run cache
    (tests/runcache.py): computed once per version of the code, whichever test, file or
    xdist worker asks first, and read back by the others."""
    # lfmujoco imported here, not at the top: MUJOCO_GL must be set before MuJoCo's GL loads
    from lfmujoco.loop import simulate
    from lfmujoco.scenario import load_scenario

    # Overrides go in before validation, as the CLI's do (--no-payload can rescue a file).
    sc = load_scenario(name, overrides)
    if variant is not None:
        (sc,) = [v for v in sc.variants() if v.label == variant]
    key = runcache.run_key(sc.model_dump_json(), name, overrides, variant)
    return runcache.cached(key, lambda: simulate(sc, progress=False))


@functools.lru_cache(maxsize=None)
def _run(name: str, overrides_json: str, variant: str | None = None):
    result = cached_run(name, json.loads(overrides_json), variant)
    return result, result.metrics


def _key(overrides: dict) -> str:
    return json.dumps(overrides, sort_keys=True)


def run_scenario(name: str, **overrides):
    """(SimResult, metrics) of a built-in scenario's whole run: computed once per pytest run
    and code version, and shared by every file and xdist worker (``cached_run``); within one
    process the same objects are returned each time, so a test must not change them.

    Dotted keys are passed as keyword dicts: ``run_scenario("nominal", **{"payload.enabled": False})``.
    """
    return _run(name, _key(overrides))


def run_variant(name: str, label: str, **overrides):
    """Like run_scenario, for one ``[[variant]]`` of a multi-run scenario."""
    return _run(name, _key(overrides), label)


def strip_wall(metrics: dict) -> dict:
    """metrics without the wall-clock entries, which differ between identical runs."""
    return {k: v for k, v in metrics.items() if k not in ("wall_time_s", "realtime_factor")}


def still_records(sc, geometry):
    """A log of ``sc``'s whole run in which nothing moves and nothing errs: every hull at
    the origin, no force, every error zero; the hulls 10 m apart. Tests set the fields
    they need."""
    import numpy as np

    from lfmujoco.logs import record_dtype

    n = int(round(sc.duration / sc.control_period))
    rec = np.zeros(n, record_dtype(geometry.n_hulls, geometry.n_hulls - 1, 0, False))
    rec["t"] = np.arange(n) * sc.control_period
    rec["hull_separation"] = rec["hull_clearance"] = 10.0
    return rec
