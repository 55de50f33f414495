"""Ready-made DEM experiments built only on the public :mod:`dem` API.

- :func:`funnel_pour`: the thesis's virtual angle-of-repose test (funnel, gate, pour onto a
  base plate with its own material, settle by an energy criterion).
- :func:`peers_pour`: the peers' LAMMPS plain-disk pile pour (``shared/peers/``).

Both return a :class:`PourResult` (final disk positions and radii, run statistics).
"""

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
           "template_bounding_radius", "PeersGeometry", "peers_pour"]
