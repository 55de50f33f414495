"""The analytic toy (validation_toy.py) as a randomized-benchmark world: shape, grain size,
base plate and drop height as factors, a humidity and an operator no effect reads, and a
term outside the registry that follows the drop height (``user_drag``)."""

from test_workflow_toy import COLUMNS, MODEL

from labkit.validation.modelfile import ModelFile
from labkit.validation.randomized import World


def toy_world() -> World:
    def truth(effect, strength, friction, design, rng):
        base = {"seeds": [1, 2], "setup": {"friction": friction},
                "conditions": {"columns": dict(COLUMNS)}}
        if effect == "rolling_resistance":
            return ModelFile.from_dict({**base, "effects": {
                "rolling_resistance": {"mu_r": strength}}}), strength
        if effect == "cohesion":
            return ModelFile.from_dict({**base, "effects": {
                "cohesion": {"gamma": strength}}}), strength
        if effect == "base_friction":
            mats = sorted(design["base_material"].astype(str).unique())
            mat = mats[int(rng.integers(len(mats)))]
            lk = {"base_material": {m: ({"effects.base_friction.mu": strength} if m == mat
                                        else {}) for m in mats}}
            return ModelFile.from_dict({**base, "conditions": {
                "columns": dict(COLUMNS), "lookup": lk}}), {mat: strength}
        if effect == "outside":
            return ModelFile.from_dict({**base, "effects": {
                "user_drag": {"k": strength}}}), None
        return ModelFile.from_dict(base), None

    return World(
        factors={"balls_per_clump": [1, 2, 4], "d50_mm": [0.3, 0.6, 1.2],
                 "base_material": ["glass", "rubber", "steel"],
                 "drop_height_mm": [100, 200, 300]},
        model=ModelFile.from_dict(MODEL), truth=truth,
        strengths={"rolling_resistance": (0.03, 0.3), "cohesion": (0.1, 0.6),
                   "base_friction": (0.05, 0.3), "outside": (0.5, 2.0)},
        friction=(0.4, 0.9),
        unused={"humidity_percent": lambda g: round(float(g.uniform(20, 80)), 1),
                "operator": lambda g: "AB"[int(g.integers(2))]},
        outside=True)
