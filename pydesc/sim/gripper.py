"""The ``physics`` outcome modes: a floating parallel-jaw gripper in SAPIEN, and released places
(DESIGN.md §5).

**Gripper.** The box hand of :func:`pydesc.sim.hand.hand_boxes` as a SAPIEN articulation, collision
boxes only (the renderer does not run here). Its root is fixed at the *pre-grasp* pose, the grasp
pose backed off ``pregrasp_m`` along −approach; below it:

* ``approach``: a shapeless carrier link on a prismatic joint along the hand's x (approach);
* ``palm``: palm plate and gripper body, on a prismatic joint along world +z (the lift), expressed
  in the hand frame, so one joint lifts whatever the hand orientation;
* ``finger+y`` / ``finger-y``: one prismatic joint each, closing along ∓y from fully open.

The approach and lift joints have stiff position drives whose targets are ramped each step (so
the hand moves at :attr:`GripperConfig.approach_speed_m_s` / ``lift_speed_m_s``). The finger drives
aim at fully closed through a stiff spring whose force is capped at :attr:`GripperConfig.grip_force_n`
(40 N per finger): on contact the spring saturates, so each finger squeezes with the cap whatever
the object's width. With the pads' friction 1.0 (averaged with the objects' 0.8) two fingers hold
≈ 2·40·0.9 = 72 N, far above the heaviest object (0.5 kg, ≈ 5 N). Gripper links ignore gravity: a
real arm carries the hand. Approach and lift at 0.25 m/s: 5 cm in 0.2 s, 10 cm in 0.4 s.

**Grasp** (:func:`simulate_grasp`): fresh physics scene at the settled poses (objects asleep until
touched, see :func:`put_to_sleep`), gripper open at the pre-grasp, approach to the grasp pose,
close until the fingers stop, lift ``lift_m`` (10 cm), hold briefly. Success iff the identified
object's centre of mass rose at least ``min_rise_m`` (5 cm) and the fingers still hold something
(opening above ``min_opening_m``). ``"missed"``: the fingers
closed (nearly) fully, i.e. nothing between them; ``"slipped"``: something was between the fingers
but the object did not come up (it slid out, or the fingers held only its edge). The in-hand pose
``T_hand_object`` is read back from the simulation at the end of the lift. About 250 steps of
1/240 s; on a 2-core machine ≈ 25 ms for an isolated bottle, ≈ 40–50 ms for a mug or in clutter.

**Place** (:func:`simulate_place`): the object is released at rest at ``T_world_hand @
T_hand_object`` in a fresh scene of the *other* objects, which sleep until touched (see
:func:`put_to_sleep`). The gripper is not simulated: the static check has already shown that the
open hand touches nothing, and an opening hand only moves away. The scene is simulated until at
rest or 2 s (:attr:`pydesc.sim.places.PlaceConfig.physics_settle_time_s`): ≈ 10–17 ms. Narrow
round-based bottles released ~10° tilted can rock on their base rim past the 2 s cap (PhysX
without PCM hardly damps it); their tilt is then judged as it is at 2 s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pydesc.geometry import HandGeometry
from pydesc.sim.hand import PAPER_HAND, hand_boxes, inner_aperture_m
from pydesc.sim.physics import PhysicsConfig, PhysicsScene, import_sapien, pose_to_matrix, quat_wxyz
from pydesc.sim.scenes import SettledScene

__all__ = [
    "GraspSimulation",
    "GripperConfig",
    "PlaceSimulation",
    "simulate_grasp",
    "simulate_place",
]


@dataclass(frozen=True)
class GripperConfig:
    """Constants of the simulated gripper (ours; the paper did not simulate the hand)."""

    grip_force_n: float = 40.0
    """Force cap of each finger's drive, newtons (a Robotiq 2F-85 squeezes with 20–235 N)."""
    finger_stiffness_n_m: float = 1.0e4
    """Finger drive spring. Closing, it aims ``grip_force_n / stiffness`` (4 mm) past fully closed,
    so the capped force applies at every opening; open, it holds the fingers against the contacts
    of the approach."""
    finger_damping_n_s_m: float = 300.0
    """Finger drive damping: limits the free closing speed to ≈ stiffness·gap/damping ≈ 1 m/s."""
    finger_mass_kg: float = 0.05
    """Mass of each finger link."""
    palm_mass_kg: float = 0.5
    """Mass of the palm link (plate + body) and of the approach carrier link."""
    arm_stiffness_n_m: float = 2.0e4
    """Position drive of the approach and lift joints (the arm holding the hand)."""
    arm_damping_n_s_m: float = 500.0
    """Damping of the approach and lift drives."""
    finger_friction: float = 1.0
    """Static and dynamic friction of the finger pads (PhysX averages it with the object's 0.8)."""
    pregrasp_m: float = 0.05
    """Back-off of the start pose along −approach, metres."""
    approach_speed_m_s: float = 0.25
    """Approach speed: 5 cm in 0.2 s."""
    lift_m: float = 0.10
    """Lift height along world +z (DESIGN.md §5: 10 cm)."""
    lift_speed_m_s: float = 0.25
    """Lift speed: 10 cm in 0.4 s."""
    max_close_time_s: float = 0.3
    """Cap on the closing phase; it ends earlier once both fingers have stopped."""
    finger_rest_speed_m_s: float = 0.005
    """A finger has stopped when its joint speed is below this."""
    hold_time_s: float = 0.1
    """Time held at the top before judging, so a slipping object has slipped."""
    min_rise_m: float = 0.05
    """Success: the object's centre of mass rose at least this much."""
    min_opening_m: float = 0.002
    """Below this finger opening the hand is (nearly) closed on nothing: ``"missed"``."""
    solver_position_iterations: int = 12
    """PhysX position iterations of the gripper (more than the objects' 4: the grip is a stiff
    contact between two drives)."""

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"GripperConfig.{name} must be non-negative and finite, got {value}")
        if self.solver_position_iterations < 1:
            raise ValueError("GripperConfig.solver_position_iterations must be at least 1")


@dataclass(frozen=True)
class GraspSimulation:
    """What :func:`simulate_grasp` saw."""

    success: bool
    reason: str
    """``"ok"``, ``"missed"`` (fingers closed on nothing) or ``"slipped"`` (object did not come up)."""
    rise_m: float
    """How far the object's centre of mass rose, metres."""
    opening_m: float
    """Distance between the fingers' inner faces at the end, metres."""
    T_hand_object: NDArray[np.float64]
    """``(4, 4)`` the object in the simulated hand frame at the end of the lift."""
    steps: int
    """Physics steps taken."""


@dataclass(frozen=True)
class PlaceSimulation:
    """What :func:`simulate_place` saw after the release."""

    tilt_deg: float
    """Tilt of the object's +z from world up after settling, degrees."""
    lowest_z_m: float
    """Height of its lowest hull vertex after settling, metres."""
    on_table: bool
    """Its centre of mass is over the table top and its lowest point within ``on_table_m`` of it."""
    at_rest: bool
    """It came to rest before the settle-time cap."""
    T_world_object: NDArray[np.float64]
    """``(4, 4)`` its final pose."""
    steps: int


def _pose(sapien, T: NDArray[np.float64]):  # (4, 4) -> sapien.Pose
    return sapien.Pose(np.asarray(T[:3, 3], dtype=np.float32), quat_wxyz(T[:3, :3]))


def _axis_frame(axis: NDArray[np.float64]) -> NDArray[np.float64]:
    """A rotation whose x column is ``axis`` (PhysX prismatic joints move along the joint frame's x)."""
    x = axis / np.linalg.norm(axis)
    helper = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    y = np.cross(helper, x)
    y /= np.linalg.norm(y)
    return np.column_stack([x, y, np.cross(x, y)])


class _Gripper:
    """The articulation in one physics scene; joint positions are metres along each joint's axis."""

    def __init__(
        self,
        sim: PhysicsScene,
        T_world_pregrasp: NDArray[np.float64],
        hand: HandGeometry,
        config: GripperConfig,
    ) -> None:
        sapien = import_sapien()
        physx = sapien.physx
        self.config = config
        self.half_aperture = 0.5 * inner_aperture_m(hand)
        boxes = {b.name: b for b in hand_boxes(hand)}
        pad = physx.PhysxMaterial(config.finger_friction, config.finger_friction, 0.0)
        contact_offset = sim.config.contact_offset_m

        def link(parent, name: str, mass: float, shapes: tuple[str, ...] = (), material=None):
            component = physx.PhysxArticulationLinkComponent(parent)
            for shape_name in shapes:
                b = boxes[shape_name]
                shape = physx.PhysxCollisionShapeBox(b.half_extents.astype(np.float32), material)
                shape.set_contact_offset(contact_offset)
                shape.set_local_pose(_pose(sapien, b.T_hand_box))
                component.attach(shape)
            component.set_mass(mass)
            # Explicit inertia of a ~10 cm block: the carrier link has no shapes to derive it from.
            component.set_inertia(np.full(3, mass * 0.01 / 6.0, dtype=np.float32))
            component.set_cmass_local_pose(sapien.Pose())
            component.set_disable_gravity(True)
            component.name = name
            entity = sapien.Entity()
            entity.set_name(name)
            entity.add_component(component)
            return component, entity

        def prismatic(component, axis_hand: NDArray[np.float64], lo: float, hi: float) -> None:
            joint = component.joint
            joint.type = "prismatic"
            frame = np.eye(4)
            frame[:3, :3] = _axis_frame(axis_hand)
            joint.pose_in_parent = _pose(sapien, frame)
            joint.pose_in_child = _pose(sapien, frame)  # child frame = parent frame at q = 0
            joint.limit = np.array([[lo, hi]], dtype=np.float32)

        # Only the palm and fingers touch anything; they share the objects' material.
        body_material = sim.material
        root, root_entity = link(None, "gripper_root", config.palm_mass_kg)
        root.joint.type = "fixed"
        approach, approach_entity = link(root, "approach", config.palm_mass_kg)
        prismatic(approach, np.array([1.0, 0.0, 0.0]), -0.5, 0.5)
        palm, palm_entity = link(approach, "palm", config.palm_mass_kg, ("palm", "body"), body_material)
        lift_axis_hand = T_world_pregrasp[:3, :3].T @ np.array([0.0, 0.0, 1.0])
        prismatic(palm, lift_axis_hand, -0.5, 0.5)
        finger_plus, plus_entity = link(palm, "finger+y", config.finger_mass_kg, ("finger+y",), pad)
        prismatic(finger_plus, np.array([0.0, -1.0, 0.0]), 0.0, self.half_aperture)
        finger_minus, minus_entity = link(palm, "finger-y", config.finger_mass_kg, ("finger-y",), pad)
        prismatic(finger_minus, np.array([0.0, 1.0, 0.0]), 0.0, self.half_aperture)

        root_entity.set_pose(_pose(sapien, T_world_pregrasp))
        entities = [root_entity, approach_entity, palm_entity, plus_entity, minus_entity]
        for entity in entities:
            sim.sapien_scene.add_entity(entity)  # same scene as the objects
        self.articulation = root.articulation
        self.articulation.set_solver_position_iterations(config.solver_position_iterations)
        self.palm = palm
        self.arm_joints = [approach.joint, palm.joint]
        self.finger_joints = [finger_plus.joint, finger_minus.joint]
        for joint in self.arm_joints:
            joint.set_drive_property(config.arm_stiffness_n_m, config.arm_damping_n_s_m)
        for joint in self.finger_joints:  # held open (target 0) with the same capped force
            joint.set_drive_property(
                config.finger_stiffness_n_m, config.finger_damping_n_s_m, config.grip_force_n
            )
            joint.set_drive_target(0.0)
        # qpos order = link order: approach, lift, finger+y, finger-y (metres of travel each).
        self.articulation.set_qpos(np.zeros(4, dtype=np.float32))

    def set_arm(self, approach_m: float, lift_m: float, speed_approach: float, speed_lift: float) -> None:
        for joint, target, speed in zip(self.arm_joints, (approach_m, lift_m), (speed_approach, speed_lift)):
            joint.set_drive_target(float(target))
            joint.set_drive_velocity_target(float(speed))

    def close(self) -> None:
        """Drive both fingers towards fully closed with the grip force cap."""
        for joint in self.finger_joints:
            # Aim past the closed limit so the spring is saturated even at the last millimetres.
            joint.set_drive_target(
                self.half_aperture + self.config.grip_force_n / self.config.finger_stiffness_n_m
            )

    def opening_m(self) -> float:
        q = np.asarray(self.articulation.get_qpos(), dtype=np.float64)
        return float(2.0 * self.half_aperture - q[2] - q[3])

    def finger_speeds(self) -> NDArray[np.float64]:
        return np.abs(np.asarray(self.articulation.get_qvel(), dtype=np.float64)[2:])

    def T_world_hand(self) -> NDArray[np.float64]:
        return pose_to_matrix(self.palm.get_entity_pose())


def put_to_sleep(sim: PhysicsScene) -> None:
    """Put every object of ``sim`` to sleep. A settled pile rebuilt in a fresh scene is not exactly
    in equilibrium (contact caches are lost): awake, a 7-bottle clutter pile drifted by up to 4.5 cm
    during a 2 s place and held the rest check up (17 ms instead of 9). Asleep, objects stay put
    until something touches them, which wakes them."""
    for body in sim.bodies:
        body.put_to_sleep()


def _com_z(sim: PhysicsScene, index: int) -> float:
    T = sim.pose(index)
    return float(T[2, :3] @ sim.models[index].center_of_mass + T[2, 3])


def simulate_grasp(
    sim: PhysicsScene,
    object_index: int,
    T_world_hand: NDArray[np.float64],
    hand: HandGeometry = PAPER_HAND,
    config: GripperConfig = GripperConfig(),
) -> GraspSimulation:
    """Approach, close and lift in ``sim`` (objects already at their settled poses); judge object
    ``object_index`` (the one :class:`~pydesc.sim.grasps.GraspOracle` identified). The caller has
    checked that the open hand touches nothing at the pre-grasp and grasp poses."""
    dt = sim.config.timestep_s
    T_pre = T_world_hand.copy()
    T_pre[:3, 3] -= config.pregrasp_m * T_world_hand[:3, 0]
    put_to_sleep(sim)
    gripper = _Gripper(sim, T_pre, hand, config)
    z0 = _com_z(sim, object_index)
    steps = 0

    # Approach: ramp the approach target, then let the drive catch up for a few steps.
    n = max(1, int(np.ceil(config.pregrasp_m / (config.approach_speed_m_s * dt))))
    for i in range(1, n + 1):
        gripper.set_arm(config.pregrasp_m * i / n, 0.0, config.approach_speed_m_s, 0.0)
        sim.step()
    gripper.set_arm(config.pregrasp_m, 0.0, 0.0, 0.0)
    sim.step(6)
    steps += n + 6

    # Close with limited force until both fingers stop (checked every 3 steps, after a short start).
    gripper.close()
    cap = max(1, int(round(config.max_close_time_s / dt)))
    closing = 0
    while closing < cap:
        sim.step(3)
        closing += 3
        if closing >= 12 and (gripper.finger_speeds() < config.finger_rest_speed_m_s).all():
            break
    steps += closing

    # Lift along world +z, then hold.
    n = max(1, int(np.ceil(config.lift_m / (config.lift_speed_m_s * dt))))
    for i in range(1, n + 1):
        gripper.set_arm(config.pregrasp_m, config.lift_m * i / n, 0.0, config.lift_speed_m_s)
        sim.step()
    gripper.set_arm(config.pregrasp_m, config.lift_m, 0.0, 0.0)
    hold = max(1, int(round(config.hold_time_s / dt)))
    sim.step(hold)
    steps += n + hold

    rise = _com_z(sim, object_index) - z0
    opening = gripper.opening_m()
    T_world_hand_now = gripper.T_world_hand()
    T_hand_object = np.linalg.inv(T_world_hand_now) @ sim.pose(object_index)
    if opening < config.min_opening_m:
        reason = "missed"
    elif rise < config.min_rise_m:
        reason = "slipped"
    else:
        reason = "ok"
    return GraspSimulation(reason == "ok", reason, rise, opening, T_hand_object, steps)


def simulate_place(
    scene: SettledScene,
    held_index: int,
    T_world_object: NDArray[np.float64],
    hull_vertices: NDArray[np.float64],
    physics: PhysicsConfig = PhysicsConfig(),
    settle_time_s: float = 2.0,
    on_table_m: float = 0.005,
) -> PlaceSimulation:
    """Release object ``held_index`` of ``scene`` at rest at ``T_world_object`` ``(4, 4)`` among the
    other objects (at their settled poses; the held one's settled copy is gone, it was picked up) and
    simulate until at rest or ``settle_time_s`` seconds. ``hull_vertices`` ``(V, 3)`` (its convex
    hull, object frame, metres) give its lowest point. It is on the table when its centre of mass
    is over the table top and its lowest point within ``on_table_m`` of z = 0 (not resting on
    another object, not fallen off)."""
    sim = PhysicsScene(physics)
    for i, (model, pose) in enumerate(zip(scene.models, scene.poses)):
        if i != held_index:
            sim.add_object(model, pose)
    put_to_sleep(sim)
    handle = sim.add_object(scene.models[held_index], T_world_object)
    result = sim.settle(settle_time_s, ignore_below_z=-0.05)
    T = sim.pose(handle)
    tilt = float(np.degrees(np.arccos(np.clip(T[2, 2], -1.0, 1.0))))
    lowest = float((hull_vertices @ T[2, :3] + T[2, 3]).min())
    com = T[:3, :3] @ sim.models[handle].center_of_mass + T[:3, 3]
    half = sim.config.table_half_extent_m
    over_table = bool(np.all(np.abs(com[:2]) < half))
    on_table = over_table and abs(lowest) <= on_table_m
    return PlaceSimulation(tilt, lowest, on_table, result.at_rest, T, result.steps)
