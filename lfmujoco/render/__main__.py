"""``python -m lfmujoco.render``: the render floor (:func:`lfmujoco.bench.benchmark_render`), as before the package."""

from lfmujoco.bench import benchmark_render

if __name__ == "__main__":
    for key, value in benchmark_render().items():
        print(f"{key:>18}: {value:.1f}" if isinstance(value, float) else f"{key:>18}: {value}")
