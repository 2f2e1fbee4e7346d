import functools
import os

# Headless by default: rendering tests pick osmesa unless told otherwise.
os.environ.setdefault("MUJOCO_GL", "osmesa")


@functools.lru_cache(maxsize=None)
def _run(name: str, overrides: tuple, variant: str | None = None):
    from lfmujoco.loop import simulate
    from lfmujoco.metrics import compute_metrics
    from lfmujoco.scenario import load_scenario

    sc = load_scenario(name)
    if variant is not None:
        sc = next(v for v in sc.variants() if v.label == variant)
    sc = sc.replace(**dict(overrides)) if overrides else sc
    result = simulate(sc, progress=False)
    return result, compute_metrics(result)


def run_scenario(name: str, **overrides):
    """(SimResult, metrics) of a built-in scenario, cached across the test session.

    Keys with dots are passed as keyword dicts: ``run_scenario("nominal", **{"payload.enabled": False})``.
    """
    return _run(name, tuple(sorted((k, _freeze(v)) for k, v in overrides.items())))


def run_variant(name: str, label: str, **overrides):
    """Like run_scenario, for one ``[[variant]]`` of a multi-run scenario."""
    return _run(name, tuple(sorted((k, _freeze(v)) for k, v in overrides.items())), label)


def _freeze(v):
    return tuple(v) if isinstance(v, list) else v
