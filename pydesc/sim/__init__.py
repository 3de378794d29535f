"""Simulation: SAPIEN physics scenes (isolation, clutter), two-view sensing by ray casting, and the
grasp/place oracle (box hand and python-fcl collisions for `assume`/`antipodal`/`static`, a floating
SAPIEN gripper for `physics`; issue 4, in progress).

```python
from pydesc.objects.pools import load_pool
from pydesc.sim import make_clutter_scene, sense_scene

scene = make_clutter_scene(load_pool("mug", "train"), seed=0)   # 7 mugs dumped and settled
sensed = sense_scene(scene)                                     # two paper views -> cloud
```
"""

from pydesc.sim.grasps import GRASP_MODES, GraspConfig, GraspOracle, GraspOutcome, reach_grasp
from pydesc.sim.gripper import GripperConfig
from pydesc.sim.physics import PhysicsConfig, PhysicsScene, SettleResult, SimulationError
from pydesc.sim.places import (
    PLACE_MODES,
    PlaceConfig,
    PlaceOracle,
    PlaceOutcome,
    reach_place,
    temporary_place_set,
    two_step_place_set,
)
from pydesc.sim.registration import RegistrationConfig, register_points
from pydesc.sim.scenes import (
    RESTING_FACES,
    SceneConfig,
    SettledScene,
    make_clutter_scene,
    make_isolation_scene,
)
from pydesc.sim.sensing import RegistrationReport, SensedScene, SensingConfig, sense_scene

__all__ = [
    "GRASP_MODES",
    "PLACE_MODES",
    "GraspConfig",
    "GraspOracle",
    "GraspOutcome",
    "GripperConfig",
    "PlaceConfig",
    "PlaceOracle",
    "PlaceOutcome",
    "reach_grasp",
    "reach_place",
    "temporary_place_set",
    "two_step_place_set",
    "RESTING_FACES",
    "PhysicsConfig",
    "PhysicsScene",
    "RegistrationConfig",
    "RegistrationReport",
    "SceneConfig",
    "SensedScene",
    "SensingConfig",
    "SettleResult",
    "SettledScene",
    "SimulationError",
    "make_clutter_scene",
    "make_isolation_scene",
    "register_points",
    "sense_scene",
]
