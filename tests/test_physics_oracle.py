"""The ``physics`` grasp and place modes with real SAPIEN: a floating gripper and released places."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pydesc.objects.generator import generate_bottle, generate_mug
from pydesc.sim.collision import nearest_rigid
from pydesc.sim.grasps import GraspConfig, grasp_oracle, reach_grasp
from pydesc.sim.gripper import GripperConfig, simulate_grasp
from pydesc.sim.places import free_table_spot, place_oracle, reach_place, two_step_place_set
from pydesc.sim.scenes import SettledScene, make_isolation_scene
from tests.hand_poses import R_SIDE, R_TOP, hand_pose


@pytest.fixture(scope="module")
def scene() -> SettledScene:
    """An upright bottle (seed 7, about 16 cm tall, body radius about 2.9 cm) at the table centre."""
    return make_isolation_scene(generate_bottle(7), seed=0, face="upright")


@pytest.fixture(scope="module")
def spot(scene) -> np.ndarray:
    return free_table_spot(scene, seed=0)


def _top_grasp(scene: SettledScene) -> np.ndarray:
    """Palm 1 cm above the cap, fingers reaching 6 cm down around the neck and shoulder."""
    x, y = scene.poses[0][:2, 3]
    return hand_pose(R_TOP, [x, y, scene.models[0].height_m + 0.01])


@pytest.fixture(scope="module")
def top_grasp(scene):
    return reach_grasp(scene, _top_grasp(scene), "physics")


# ----------------------------------------------------------------------------- grasps


def test_physics_top_grasp_lifts_the_upright_bottle_and_reads_back_its_in_handhand_pose(scene, top_grasp):
    assert top_grasp.success and top_grasp.reason == "ok" and top_grasp.mode == "physics"
    assert top_grasp.object_index == 0
    T = _top_grasp(scene)
    lifted = simulate_grasp(scene.physics(), 0, T)
    assert lifted.success and lifted.rise_m == pytest.approx(0.10, abs=0.01)
    # Closed on the 5.8 cm shoulder, not fully shut and not still open (8.5 cm).
    assert 0.03 < lifted.opening_m < 0.07
    # The in-hand pose is the simulation's, close to (not equal to) the rigid attachment of `assume`:
    # the fingers centre the bottle and it sags a little in the grip.
    assumed = reach_grasp(scene, T, "assume").T_hand_object
    T_ho = top_grasp.T_hand_object
    assert T_ho is not None and not np.array_equal(T_ho, assumed)
    assert np.linalg.norm(T_ho[:3, 3] - assumed[:3, 3]) < 0.01
    angle = np.degrees(np.arccos(np.clip((np.trace(T_ho[:3, :3].T @ assumed[:3, :3]) - 1) / 2, -1, 1)))
    assert angle < 5.0


def test_physics_grasps_are_deterministic(scene, top_grasp):
    again = simulate_grasp(scene.physics(), 0, _top_grasp(scene))
    # The oracle hands out the read-back pose projected onto SO(3) (float32 physics drifts off it).
    np.testing.assert_array_equal(nearest_rigid(again.T_hand_object), top_grasp.T_hand_object)


def test_physics_grasp_that_misses_the_bottle_fails(scene):
    moved = _top_grasp(scene)
    moved[1, 3] += 0.10  # 10 cm sideways: nothing in the closing region
    out = reach_grasp(scene, moved, "physics")
    assert not out.success and out.reason == "no object" and out.T_hand_object is None
    # Fingertips 9 mm into the side of the bottle: it is in the closing region (assume succeeds) and
    # the open hand touches nothing, but the closing fingertips squeeze it out (it falls over) and
    # close on nothing.
    tips = hand_pose(R_SIDE, [-0.08, 0.0, 0.095])
    assert reach_grasp(scene, tips, "assume").success
    out = reach_grasp(scene, tips, "physics")
    assert not out.success and out.reason == "missed" and out.object_index == 0


def test_physics_grasp_rejects_a_hand_in_the_table_without_simulating(scene):
    into_table = hand_pose(R_SIDE, [-0.05, 0.0, 0.01])  # fingers span z ∈ [−1, 3] cm
    out = reach_grasp(scene, into_table, "physics")
    assert not out.success and out.reason == "hand collision" and out.object_index == 0


def test_physics_grasp_outcomes_are_memoized(scene):
    config = GraspConfig(gripper=GripperConfig(grip_force_n=39.0))  # a fresh oracle
    oracle = grasp_oracle(scene, config)
    first = reach_grasp(scene, _top_grasp(scene), "physics", config)
    assert reach_grasp(scene, _top_grasp(scene), "physics", config) is first
    assert (oracle.hits, oracle.misses) == (1, 1)


def test_gripper_config_rejects_bad_values():
    with pytest.raises(ValueError, match="grip_force_n"):
        GripperConfig(grip_force_n=-1.0)
    with pytest.raises(ValueError, match="lift_m"):
        GripperConfig(lift_m=float("nan"))


# ----------------------------------------------------------------------------- places


def test_physics_down_place_after_the_physics_grasp_succeeds_and_10_cm_higher_is_too_high(
    scene, spot, top_grasp
):
    places = two_step_place_set(spot)[:21]  # the down family
    static = [reach_place(scene, 0, top_grasp.T_hand_object, P, "static") for P in places]
    good = next(i for i, o in enumerate(static) if o.success)
    out = reach_place(scene, 0, top_grasp.T_hand_object, places[good], "physics")
    assert out.success and out.reason == "ok" and out.reward == 1.0 and out.mode == "physics"
    assert out.tilt_deg < 2.0 and 0.0 < out.gap_m <= 0.03  # tilt after settling, gap at the release
    too_high = places[good].copy()
    too_high[2, 3] += 0.10
    out = reach_place(scene, 0, top_grasp.T_hand_object, too_high, "physics")
    assert not out.success and out.reason == "too high" and out.reward == 0.0
    assert out.gap_m == pytest.approx(static[good].gap_m + 0.10, abs=1e-9)


def test_static_and_physics_agree_on_the_clear_cut_down_places(scene, spot, top_grasp):
    """Over the whole down family (5–25 cm): too low (collision), a few good heights, too high."""
    reasons = {}
    for mode in ("static", "physics"):
        reasons[mode] = [reach_place(scene, 0, top_grasp.T_hand_object, P, mode).reason
                         for P in two_step_place_set(spot)[:21]]  # fmt: skip
    assert reasons["static"] == reasons["physics"]
    assert set(reasons["physics"]) == {"collision", "ok", "too high"}


def test_tilted_place_of_a_narrow_bottle_passes_static_but_falls_over_in_physics():
    """The disagreement ``physics`` exists for. Bottle 53 has an elliptical section: along its narrow
    axis its base reaches only ~1.4 cm from the axis while its centre of mass is ~7 cm up, so it
    tips over beyond atan(1.4/7) ≈ 11°. Released 15° tilted towards that side, 5 mm above the table,
    it passes the paper's static test (tilt ≤ 20°, gap ≤ 3 cm, no collision) but in physics it
    lands on its rim and topples onto its side. Released 8° tilted, both modes agree on success
    (physics: it rights itself)."""
    scene = make_isolation_scene(generate_bottle(53), seed=0, face="upright")
    model = scene.models[0]
    grasp = reach_grasp(scene, _top_grasp(scene), "assume")
    spot = free_table_spot(scene, seed=0)
    v = model.vertices
    base = v[v[:, 2] < 1e-3, :2] - model.center_of_mass[:2]
    radius = np.linalg.norm(base, axis=1)
    rim = radius > 0.5 * radius.max()  # the base ring, not its centre
    narrow = np.append(base[rim][np.argmin(radius[rim])], 0.0)
    assert np.degrees(np.arctan2(np.linalg.norm(narrow), model.center_of_mass[2])) < 12.0
    axis = np.cross([0.0, 0.0, 1.0], narrow / np.linalg.norm(narrow))  # tilts +z towards `narrow`
    outcomes = {}
    for tilt_deg in (8.0, 15.0):
        R = scene.poses[0][:3, :3] @ Rotation.from_rotvec(np.radians(tilt_deg) * axis).as_matrix()
        lowest = (v @ R.T)[:, 2].min()
        T_world_object = hand_pose(R, [spot[0], spot[1], 0.005 - lowest])
        T_world_hand = T_world_object @ np.linalg.inv(grasp.T_hand_object)
        outcomes[tilt_deg] = {
            mode: reach_place(scene, 0, grasp.T_hand_object, T_world_hand, mode)
            for mode in ("static", "physics")
        }
    static, physics = outcomes[15.0]["static"], outcomes[15.0]["physics"]
    assert static.success and static.tilt_deg == pytest.approx(15.0, abs=0.01)
    assert static.gap_m == pytest.approx(0.005, abs=1e-6)
    assert not physics.success and physics.reason == "fell over" and physics.tilt_deg > 60.0
    assert physics.gap_m == pytest.approx(0.005, abs=1e-6)
    assert outcomes[8.0]["static"].success and outcomes[8.0]["physics"].success
    assert outcomes[8.0]["physics"].tilt_deg < 2.0
    # A temporary place (upright=False, the multi-step task's) succeeds wherever the object comes
    # to rest on the table: the same simulation, only the tilt verdict differs.
    lying = place_oracle(scene).outcome(0, grasp.T_hand_object, T_world_hand, "physics", upright=False)
    assert lying.success and lying.reason == "ok" and lying.tilt_deg == physics.tilt_deg
    np.testing.assert_array_equal(lying.T_world_object_after, physics.T_world_object_after)


def test_physics_place_into_the_table_is_a_collision_and_is_memoized(scene, spot, top_grasp):
    oracle = place_oracle(scene)
    low = two_step_place_set(spot)[0]  # grasp frame 5 cm up: the bottle reaches into the table
    first = reach_place(scene, 0, top_grasp.T_hand_object, low, "physics")
    assert first.reason == "collision" and "table" in first.collisions
    hits = oracle.hits
    assert reach_place(scene, 0, top_grasp.T_hand_object, low, "physics") is first
    assert oracle.hits == hits + 1


def test_tilted_place_of_a_mug_fails_static_but_rights_itself_in_physics():
    """The opposite disagreement: a squat mug (seed 2, ~10 cm tall, wide base, low centre of mass)
    released 25° tilted, 5 mm above the table, fails the paper's 20° rule but in physics it drops
    back onto its base and stands."""
    scene = make_isolation_scene(generate_mug(2), seed=0, face="upright")
    model = scene.models[0]
    grasp = reach_grasp(scene, _top_grasp(scene), "assume")  # any in-hand pose: only the release matters
    spot = free_table_spot(scene, seed=0)
    R = (
        Rotation.from_rotvec(np.radians(25.0) * np.array([1.0, 0.0, 0.0])).as_matrix()
        @ scene.poses[0][:3, :3]
    )
    lowest = (model.vertices @ R.T)[:, 2].min()
    T_world_hand = hand_pose(R, [spot[0], spot[1], 0.005 - lowest]) @ np.linalg.inv(grasp.T_hand_object)
    static = reach_place(scene, 0, grasp.T_hand_object, T_world_hand, "static")
    assert not static.success and static.reason == "tilt" and static.tilt_deg == pytest.approx(25.0, abs=0.01)
    physics = reach_place(scene, 0, grasp.T_hand_object, T_world_hand, "physics")
    assert physics.success and physics.reason == "ok" and physics.tilt_deg < 2.0
