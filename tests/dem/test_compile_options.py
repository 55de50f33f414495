"""Every kernel of ``dem`` is compiled with one error model.

Numba compiles a numpy overload (``np.empty``, ...) once per error model of its caller, so a
kernel left on the default model compiles its own copies on a cold start
(benchmarks/README.md, "Cold compile, session 30")."""

import importlib
import pkgutil

from numba.core.registry import CPUDispatcher

import dem


def _dispatchers():
    for info in pkgutil.walk_packages(dem.__path__, "dem."):
        mod = importlib.import_module(info.name)
        for name, obj in vars(mod).items():
            if isinstance(obj, CPUDispatcher) and obj.py_func.__module__ == mod.__name__:
                yield f"{mod.__name__}.{name}", obj


def test_every_kernel_uses_the_numpy_error_model():
    found = dict(_dispatchers())
    # the list builds, integrators, contact laws and effects are all among them
    assert {"dem.neighbours.build_pairs_eff", "dem.integration.integrate_clumps",
            "dem.contact_laws.normal_hertz", "dem.effects.rolling.rolling_contact"} <= set(found)
    other = [n for n, d in found.items() if d.targetoptions.get("error_model") != "numpy"]
    assert other == []


def test_the_generated_step_kernels_use_it_too():
    import sys

    from dem import _codegen

    for law, threads in (("hertz", 1), ("linear", 1), ("hertz", 2)):
        kernel = _codegen.compose(law, [], threads)
        module = sys.modules[kernel.py_func.__module__]
        found = {n: d for n, d in vars(module).items() if isinstance(d, CPUDispatcher)
                 and d.py_func.__module__ == module.__name__}
        assert "run_block" in found and "_record_peak" in found
        assert all(d.targetoptions.get("error_model") == "numpy" for d in found.values())
