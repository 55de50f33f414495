"""Base-plate friction: its own friction coefficient for ball-wall contacts with one material.

A ``config`` effect: it sets the pair friction of every material with the plate material (the
same as ``sim.set_pair(m, plate, friction=...)`` for each m), keeping each pair's restitution.
"""

from dem.effects import Effect, register_effect


@register_effect
class BasePlateFriction(Effect):
    name = "base_plate_friction"
    doc = "friction (-) of every ball material against the wall material `material` (id or name)"
    kind = "config"
    dissipative = True
    n_history = 0
    defaults = {"material": None, "friction": None}

    def validate(self):
        if not self.params["friction"] >= 0.0:
            raise ValueError("base_plate_friction: friction must be >= 0")

    def configure(self, sim):
        plate = sim._material_id(self.params["material"])
        for m in range(len(sim._materials)):
            _, e, dmp = sim._pair_props(m, plate)
            sim.set_pair(m, plate, friction=float(self.params["friction"]), restitution=e,
                         damping=dmp)
