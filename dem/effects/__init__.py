"""Physical effects the user switches on by name: ``sim.add_effect(name, **params)``.

An effect is a small class registered with :func:`register_effect`. It declares

- ``name`` and ``doc``;
- ``kind``: ``"contact"`` (a force/moment at each ball-ball and ball-wall contact),
  ``"body"`` (a force/moment on each ball) or ``"config"`` (changes settings, no kernel);
- ``kernel``: the Numba function the composed step kernel calls (contact or body signature,
  see docs/effects_guide.md);
- ``n_history``: number of per-contact history slots it owns (kept across steps, zeroed when
  the contact opens);
- ``history_swap``: per slot, the factor its value takes when the pair's two balls trade
  places in the list (+1 for a value symmetric in the two, -1 for one that follows
  ``i - j``), so :meth:`dem.Simulation.renumber` can carry it; ``None`` (unknown) makes
  ``renumber`` refuse while the effect is on;
- ``defaults``: parameter names and default values (``None`` = required);
- ``pack(params, sim) -> np.ndarray`` turning the parameters into the float64 array the kernel
  reads;
- ``dissipative``: True if it can only remove energy (keeps the energy blow-up check on).

The step kernel is composed at build time from the enabled effects (``dem._codegen``), so adding
an effect needs no edit of the time-step loop.
"""

import numpy as np

_REGISTRY = {}


class Effect:
    """Base class of an effect (see module docstring)."""

    name = ""
    doc = ""
    kind = "contact"
    kernel = None
    n_history = 0
    history_swap = None
    defaults = {}
    #: True if the effect never adds mechanical energy (the run's energy blow-up check stays on)
    dissipative = False

    def __init__(self, **params):
        unknown = set(params) - set(self.defaults)
        if unknown:
            raise ValueError(
                f"effect {self.name!r}: unknown parameter(s) {sorted(unknown)}; "
                f"expected {sorted(self.defaults)}"
            )
        values = dict(self.defaults)
        values.update(params)
        missing = [k for k, v in values.items() if v is None and k not in self.optional]
        if missing:
            raise ValueError(f"effect {self.name!r}: missing parameter(s) {missing}")
        self.params = values
        self.validate()

    optional = ()

    def validate(self):
        """Check parameter values; raise ValueError naming the parameter."""

    def pack(self, sim):
        """Parameters as the float64 array the kernel receives."""
        return np.zeros(1)

    def configure(self, sim):
        """For ``kind == "config"``: apply the settings to the simulation."""

    @property
    def kernel_path(self):
        return f"{self.kernel.__module__}:{self.kernel.__name__}"

    def to_dict(self):
        return {"name": self.name, "params": dict(self.params)}


def register_effect(cls):
    """Class decorator adding an :class:`Effect` subclass to the registry under ``cls.name``."""
    if not cls.name:
        raise ValueError("an effect needs a name")
    if cls.kind not in ("contact", "body", "config"):
        raise ValueError(f"effect {cls.name!r}: kind must be contact, body or config")
    _REGISTRY[cls.name] = cls
    return cls


def get_effect(name):
    """The registered effect class called ``name``."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ValueError(
            f"unknown effect {name!r}; available: {sorted(_REGISTRY)}"
        ) from None


def available_effects():
    """``{name: doc}`` of every registered effect.

    >>> {"air_drag", "base_plate_friction", "cohesion", "rolling_resistance"} <= set(
    ...     available_effects())
    True
    """
    return {k: v.doc for k, v in sorted(_REGISTRY.items())}


from dem.effects import air_drag, base_plate, cohesion, rolling  # noqa: E402,F401
