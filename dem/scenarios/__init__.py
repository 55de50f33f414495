"""Ready-made DEM experiments built only on the public :mod:`dem` API.

- :func:`funnel_pour`: the thesis's virtual angle-of-repose test (funnel, gate, pour onto a
  base plate with its own material, settle by an energy criterion).
- :func:`peers_pour`: the peers' LAMMPS plain-disk pile pour (``shared/peers/``).
- :func:`rotating_drum`: the dynamic angle of repose in a turning drum.

The heaps return a :class:`PourResult` (final disk positions and radii, run statistics), the
drum a :class:`DrumResult` (the sampled surface angles, their mean and its error).
"""

from dem.scenarios.drum import DrumGeometry, DrumResult, drum_radius, rotating_drum
from dem.scenarios.funnel import (
    ContactSpec,
    FunnelGeometry,
    GrainSet,
    PourResult,
    funnel_pour,
    template_bounding_radius,
)
from dem.scenarios.pile import PeersGeometry, peers_pour

__all__ = ["ContactSpec", "FunnelGeometry", "GrainSet", "PourResult", "funnel_pour",
           "template_bounding_radius", "PeersGeometry", "peers_pour",
           "DrumGeometry", "DrumResult", "drum_radius", "rotating_drum"]
