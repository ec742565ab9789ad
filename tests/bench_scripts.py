"""The benchmark scripts under benchmarks/ are files, not a package: load one as a module by name."""

import importlib.util
from pathlib import Path

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def load_bench(name: str):
    """``benchmarks/<name>.py`` as a module, e.g. ``load_bench("bench_import_latency")``."""
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
