"""The planning entry point on scenes rendered by our own ray caster and written to files: JSON
structure, ranking, table clearance, batched vs one-by-one scoring, the env's pipeline, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from pydesc.envs.two_step import make
from pydesc.geometry import CandidateConfig, render_descriptors, sample_grasp_candidates
from pydesc.learn.networks import MultiStepQNet, TwoStepQNet
from pydesc.learn.weights import WeightsMetadata, load_weights, save_weights
from pydesc.plan import plan, plan_main
from pydesc.pointclouds import cloud_from_views, load_views, write_pcd, write_ply
from pydesc.sim.places import hand_clears_table, two_step_place_set

SAMPLES = 12  # few candidates: the LeNet branch costs ~5 ms per image on 2 cores


@pytest.fixture(autouse=True, scope="module")
def _one_torch_thread():
    """One intra-op thread: on a shared 2-core machine two threads made a single-image forward
    ~20× slower (0.13 s vs 7 ms); restored afterwards."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def _save(path, net, **kw):
    meta = WeightsMetadata.for_network(net, category="bottle", scenario="isolation", **kw)
    return str(save_weights(path, net, meta))


@pytest.fixture(scope="module")
def files(tmp_path_factory, bottle_scene):
    """The bottle scene's two views in the camera frame (a binary PLY and a PCD), poses as .npy and
    .json, and randomly initialized two-step weights."""
    d = tmp_path_factory.mktemp("plan")
    _, views, _ = bottle_scene
    clouds, poses = [], []
    for v, T in enumerate(views.camera_poses):
        world = views.points[views.view_index == v].astype(np.float64)
        camera = (world - T[:3, 3]) @ T[:3, :3]
        clouds.append(str(write_ply(d / "v0.ply", camera) if v == 0 else write_pcd(d / "v1.pcd", camera)))
        if v == 0:
            np.save(d / "T0.npy", T)
            poses.append(str(d / "T0.npy"))
        else:
            (d / "T1.json").write_text(json.dumps({"T_world_camera": T.tolist()}))
            poses.append(str(d / "T1.json"))
    torch.manual_seed(0)
    weights = _save(d / "w.pt", TwoStepQNet())
    return {"dir": d, "clouds": clouds, "poses": poses, "weights": weights}


def _argv(files, *extra):
    argv = list(files["clouds"])
    for p in files["poses"]:
        argv += ["--pose", p]
    return argv + ["--weights", files["weights"], "--samples", str(SAMPLES), *extra]


@pytest.fixture(scope="module")
def result(files):
    out = files["dir"] / "plan.json"
    assert plan_main(_argv(files, "--out", str(out), "--top-k", "5")) == 0
    return json.loads(out.read_text())


def test_json_structure(result):
    assert result["format"] == "pydesc-plan/1"
    counts = result["metadata"]["counts"]
    assert (
        counts["views"] == 2 and counts["grasp_candidates"] > 5 and counts["places"] == len(result["places"])
    )
    assert len(result["grasps"]) == 5 and len(result["grasp_q_values"]) == counts["grasp_candidates"]
    for g in result["grasps"]:
        T = np.asarray(g["T_world_hand"])
        assert T.shape == (4, 4)
        np.testing.assert_allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-9)
        np.testing.assert_allclose(T[:3, 0], g["approach"])
        assert 0.002 <= g["width_m"] <= 0.10
    place = result["place"]
    assert {"slot", "family", "height_m", "q", "T_world_hand", "for_grasp"} <= set(place)
    assert place["for_grasp"] == result["grasps"][0]["index"]
    assert result["metadata"]["weights"]["kind"] == "two-step"
    assert set(result["metadata"]["timings"]) >= {"cloud_s", "candidates_s", "descriptors_s", "network_s"}


def test_ranking_is_sorted_and_place_is_best(result):
    q = [g["q"] for g in result["grasps"]]
    assert q == sorted(q, reverse=True)
    assert q[0] == max(result["grasp_q_values"])
    assert [g["index"] for g in result["grasps"]] == list(
        np.argsort(-np.asarray(result["grasp_q_values"]))[:5]
    )
    assert result["place"]["q"] == max(p["q"] for p in result["places"])


def test_chosen_hands_clear_the_table(result):
    place = np.asarray(result["place"]["T_world_hand"])
    assert hand_clears_table(place[None])[0]
    # Every kept place clears the table; the paper set keeps all 42 at a free spot.
    assert len(result["places"]) == 42
    for p in result["places"][::7]:  # the slot's family and height describe its pose
        T = two_step_place_set(result["place_spot_xy"])[p["slot"]]
        assert T[2, 3] + 0.02 * T[2, 0] == pytest.approx(p["height_m"])  # grasp frame 2 cm past the palm
        assert (T[:3, 0] @ [0, 0, -1] > 0.99) == (p["family"] == "down")
    grasp = np.asarray(result["grasps"][0]["T_world_hand"])
    assert hand_clears_table(grasp[None])[0]


def test_batched_scores_equal_one_by_one(files, result):
    """Differential test of the batching: recompute the candidates and score each on its own."""
    views, _ = load_views(files["clouds"], files["poses"])
    cloud = cloud_from_views(views)
    found = sample_grasp_candidates(cloud, CandidateConfig(n_samples=SAMPLES), seed=0)
    net, meta = load_weights(files["weights"])
    images = torch.from_numpy(render_descriptors(cloud, found.poses, meta.descriptor, dtype=np.uint8))
    grasp_vector = torch.zeros(1, 44)
    grasp_vector[0, 0] = 1.0
    with torch.no_grad():
        single = np.array([float(net(images[i : i + 1], grasp_vector)) for i in range(len(found))])
    np.testing.assert_allclose(result["grasp_q_values"], single, rtol=1e-5, atol=1e-6)
    best = int(np.argmax(single))
    assert result["grasps"][0]["index"] == best
    for p in result["places"]:
        v = torch.zeros(1, 44)
        v[0, 1], v[0, 2 + p["slot"]] = 1.0, 1.0
        with torch.no_grad():
            assert float(net(images[best : best + 1], v)) == pytest.approx(p["q"], rel=1e-5, abs=1e-6)


def test_place_xy_and_table_height(files, bottle_scene):
    """The whole scene lifted by 0.3 m with --table-z 0.3: the same candidates, lifted."""
    _, views, _ = bottle_scene
    lift = np.eye(4)
    lift[2, 3] = 0.3
    pairs = [(views.points[views.view_index == v] + np.float32([0, 0, 0.3]), lift @ T) for v, T in
             enumerate(views.camera_poses)]  # fmt: skip
    common = dict(n_samples=SAMPLES, top_k=3, points_frame="world", place_xy=(0.25, -0.3))
    low_pairs = [(views.points[views.view_index == v], T) for v, T in enumerate(views.camera_poses)]
    low = plan(low_pairs, files["weights"], **common)
    high = plan(pairs, files["weights"], table_z=0.3, **common)
    assert high["place_spot_xy"] == [0.25, -0.3]
    place = np.asarray(high["place"]["T_world_hand"])
    np.testing.assert_allclose(place[:2, 3] + 0.02 * place[:2, 0], [0.25, -0.3], atol=1e-9)  # grasp frame
    lowered = place.copy()
    lowered[2, 3] -= 0.3
    assert hand_clears_table(lowered[None])[0]
    n_low, n_high = low["metadata"]["counts"], high["metadata"]["counts"]
    assert n_high["cloud_voxels"] == pytest.approx(n_low["cloud_voxels"], rel=0.02)


def test_same_candidates_as_the_environment(tmp_path):
    """The env's sensed views written to files and planned on give the env's cloud and candidate
    count (same processing, same sampler seed)."""
    env = make("two-step-isolation", n_samples=SAMPLES)
    env.reset(seed=3)
    data = env.data
    views = data.sensed.views
    argv = []
    for v in range(len(views.camera_poses)):
        argv.append(str(write_ply(tmp_path / f"v{v}.ply", views.points[views.view_index == v])))
    for T in views.camera_poses:
        # `--pose=` form: an inline pose may start with a minus sign, which argparse takes for an option.
        argv.append("--pose=" + ",".join(repr(float(x)) for x in T.ravel()))
    # The candidate seed as build_scene draws it (pool index, then scene/sense/candidate/spot seeds).
    rng = np.random.default_rng([3, data.draw])
    rng.integers(len(env.pool))
    candidate_seed = int(rng.integers(1 << 62, size=4)[2])
    torch.manual_seed(1)
    net = TwoStepQNet()
    meta = WeightsMetadata.for_network(net, category="bottle", scenario="isolation")
    weights = str(save_weights(tmp_path / "w.pt", net, meta, half=True))
    out = tmp_path / "p.json"
    argv += ["--weights", weights, "--points-frame", "world", "--seed", str(candidate_seed)]
    argv += ["--samples", str(SAMPLES), "--out", str(out)]
    assert plan_main(argv) == 0
    counts = json.loads(out.read_text())["metadata"]["counts"]
    assert counts["cloud_voxels"] == len(data.sensed.cloud)
    assert counts["grasp_candidates"] == len(data.candidates)
    assert counts["places"] == len(data.place_ids)


# ----------------------------------------------------------------------------- bad input


def _fails(argv, capsys, message):
    assert plan_main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("pydesc: error: ") and message in err and "Traceback" not in err
    return err


def test_bad_cloud_files(files, capsys, tmp_path):
    argv = _argv(files)
    _fails([str(tmp_path / "gone.ply")] + argv[1:], capsys, "no such file")
    write_ply(tmp_path / "nan.ply", np.full((10, 3), np.nan))
    _fails([str(tmp_path / "nan.ply")] + argv[1:], capsys, "none of its 10 points is finite")
    (tmp_path / "bad.pcd").write_text("FIELDS x y z\n")
    _fails([str(tmp_path / "bad.pcd")] + argv[1:], capsys, "malformed header")
    (tmp_path / "c.txt").write_text("1 2 3\n")
    _fails([str(tmp_path / "c.txt")] + argv[1:], capsys, "unknown extension")


def test_no_points_above_the_table(files, capsys):
    _fails(_argv(files, "--table-z", "1.5"), capsys, "no point is left after table removal")


def test_nan_points_are_dropped_with_a_warning(files, capsys, tmp_path):
    views, _ = load_views(files["clouds"], files["poses"])
    pts = np.concatenate([views[0][0], np.full((7, 3), np.nan, np.float32)])
    np.save(tmp_path / "w.npy", pts)
    argv = _argv(files, "--points-frame", "world", "--out", str(tmp_path / "p.json"))
    argv[0] = str(tmp_path / "w.npy")
    argv[1] = str(tmp_path / "w.npy")  # both views: view 0's world points with NaNs
    assert plan_main(argv) == 0
    assert "dropped 7 non-finite" in capsys.readouterr().err
    assert json.loads((tmp_path / "p.json").read_text())["metadata"]["counts"]["dropped_non_finite"] == 14


def test_bad_weights(files, capsys, tmp_path):
    data = open(files["weights"], "rb").read()
    (tmp_path / "trunc.pt").write_bytes(data[: len(data) // 3])
    _fails(_argv(files)[:-4] + ["--weights", str(tmp_path / "trunc.pt")], capsys, "truncated or corrupt")
    _fails(_argv(files)[:-4] + ["--weights", str(tmp_path / "none.pt")], capsys, "does not exist")
    w15 = _save(tmp_path / "w15.pt", TwoStepQNet(15), descriptor=_unknown_space())
    _fails(_argv(files)[:-4] + ["--weights", w15], capsys, "unknown-space")
    wm = _save(tmp_path / "wm.pt", MultiStepQNet())
    _fails(_argv(files)[:-4] + ["--weights", wm], capsys, "multi-step")
    w43 = _save(tmp_path / "w43.pt", TwoStepQNet(12, 43))
    _fails(_argv(files)[:-4] + ["--weights", w43], capsys, "afterstate vectors of 43")


def _unknown_space():
    from pydesc.geometry import DescriptorConfig

    return DescriptorConfig(unknown_space=True)


def test_bad_arguments(files, capsys):
    _fails(_argv(files)[:1] + ["--pose", files["poses"][0], "--pose", files["poses"][1], "--weights",
            files["weights"]], capsys, "1 cloud(s) but 2 pose(s)")  # fmt: skip
    _fails(_argv(files, "--bogus"), capsys, "unrecognized arguments")
    _fails(files["clouds"] + ["--weights", files["weights"]], capsys, "--pose")
    _fails(_argv(files, "--top-k", "0"), capsys, "top_k")
    argv = _argv(files)
    argv[argv.index("--pose") + 1] = "1,2,3"
    _fails(argv, capsys, "camera pose '1,2,3'")
    _fails(_argv(files, "--place-xy", "nan", "0"), capsys, "place_xy")
