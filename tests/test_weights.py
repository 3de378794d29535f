"""Weights files: round trips (fp32 exact, fp16 close), and every way a file can be unusable."""

from __future__ import annotations

import os

import pytest
import torch

from pydesc.geometry import DescriptorConfig
from pydesc.learn.networks import MultiStepQNet, TwoStepQNet
from pydesc.learn.weights import (
    FORMAT_NAME,
    FORMAT_VERSION,
    WeightsError,
    WeightsMetadata,
    _digest,
    check_compatible,
    load_weights,
    save_weights,
)


def _net(seed: int = 0, channels: int = 12) -> TwoStepQNet:
    torch.manual_seed(seed)
    return TwoStepQNet(channels)


def _meta(net: torch.nn.Module, **kw) -> WeightsMetadata:
    kw.setdefault("descriptor", DescriptorConfig(unknown_space=net.channels == 15))
    return WeightsMetadata.for_network(
        net, category="bottle", scenario="isolation", provenance={"commit": "abc", "rounds": 3}, **kw
    )


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    d = tmp_path_factory.mktemp("weights")
    net = _net()
    return (
        net,
        save_weights(d / "w32.pt", net, _meta(net)),
        save_weights(d / "w16.pt", net, _meta(net), half=True),
    )


def _batch(channels: int = 12, n: int = 4):
    g = torch.Generator().manual_seed(1)
    images = torch.randint(0, 256, (n, channels, 60, 60), generator=g, dtype=torch.uint8)
    vectors = torch.zeros(n, 44)
    vectors[:, 0] = 1.0
    return images, vectors


def _write_payload(path, payload) -> None:
    with open(path, "wb") as f:
        torch.save(payload, f)


def _payload(net, meta_dict, **over):
    state = {k: v.clone() for k, v in net.state_dict().items()}
    p = {"format": FORMAT_NAME, "format_version": FORMAT_VERSION, "metadata": meta_dict, "state_dict": state}
    p.update(over)
    p["sha256"] = _digest(p["metadata"], p["state_dict"])
    return p


def test_fp32_round_trip_is_exact(saved):
    net, p32, _ = saved
    loaded, meta = load_weights(p32)
    assert isinstance(loaded, TwoStepQNet) and not loaded.training
    for k, v in net.state_dict().items():
        assert torch.equal(v, loaded.state_dict()[k])
    assert meta == _meta(net)
    images, vectors = _batch()
    with torch.no_grad():
        assert torch.equal(net(images, vectors), loaded(images, vectors))


def test_fp16_round_trip_is_close_and_small(saved):
    net, p32, p16 = saved
    loaded, _ = load_weights(p16)
    for k, v in loaded.state_dict().items():
        assert v.dtype == torch.float32
        torch.testing.assert_close(v, net.state_dict()[k], atol=1e-3, rtol=1e-3)
    images, vectors = _batch()
    with torch.no_grad():
        torch.testing.assert_close(loaded(images, vectors), net(images, vectors), atol=1e-2, rtol=1e-2)
    assert os.path.getsize(p16) < 0.55 * os.path.getsize(p32)


def test_multi_step_round_trip(tmp_path):
    torch.manual_seed(3)
    net = MultiStepQNet(12, 53, 51)
    loaded, meta = load_weights(save_weights(tmp_path / "m.pt", net, _meta(net)))
    assert isinstance(loaded, MultiStepQNet) and meta.kind == "multi-step"
    assert meta.vector_dims == {"state_dim": 53, "action_dim": 51}
    assert all(torch.equal(v, loaded.state_dict()[k]) for k, v in net.state_dict().items())


def test_save_is_atomic_and_leaves_no_temp_files(tmp_path, saved):
    net = saved[0]
    target = tmp_path / "w.pt"
    save_weights(target, net, _meta(net))
    save_weights(target, net, _meta(net), half=True)  # overwrite in place
    assert sorted(p.name for p in tmp_path.iterdir()) == ["w.pt"]
    assert load_weights(target)[1].kind == "two-step"


def test_saved_weights_are_readable_by_others(tmp_path, saved):
    # They ship in the package: tempfile.mkstemp's 0600 made them unreadable to other users.
    import os
    import stat

    net = saved[0]
    umask = os.umask(0o022)
    try:
        path = save_weights(tmp_path / "w.pt", net, _meta(net))
    finally:
        os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644


def test_save_rejects_metadata_of_another_network(tmp_path):
    net = _net()
    with pytest.raises(WeightsError, match="the network is two-step / 12 channels"):
        save_weights(tmp_path / "w.pt", net, _meta(_net(channels=15)))
    with pytest.raises(WeightsError, match="JSON-compatible"):
        save_weights(tmp_path / "w.pt", net, WeightsMetadata.for_network(net, provenance={"x": object()}))
    assert not (tmp_path / "w.pt").exists()


def test_missing_file(tmp_path):
    with pytest.raises(WeightsError, match="does not exist"):
        load_weights(tmp_path / "nope.pt")


@pytest.mark.parametrize("fraction", [0.0, 0.01, 0.5, 0.99])
def test_truncated_file(tmp_path, saved, fraction):
    data = saved[1].read_bytes()
    bad = tmp_path / "t.pt"
    bad.write_bytes(data[: int(len(data) * fraction)])
    with pytest.raises(WeightsError, match="truncated or corrupt"):
        load_weights(bad)


@pytest.mark.parametrize("where", [0.25, 0.5, 0.75, 0.9])
def test_flipped_bytes(tmp_path, saved, where):
    data = bytearray(saved[1].read_bytes())
    i = int(len(data) * where)
    data[i : i + 4] = bytes(b ^ 0x5A for b in data[i : i + 4])
    bad = tmp_path / "f.pt"
    bad.write_bytes(bytes(data))
    with pytest.raises(WeightsError, match="corrupt|checksum"):
        load_weights(bad)


def test_edited_metadata_fails_the_checksum(tmp_path, saved):
    net = saved[0]
    p = _payload(net, _meta(net).to_dict())
    p["metadata"]["category"] = "mug"  # edited after the digest was computed
    _write_payload(tmp_path / "e.pt", p)
    with pytest.raises(WeightsError, match="checksum mismatch"):
        load_weights(tmp_path / "e.pt")


def test_wrong_format_version(tmp_path, saved):
    net = saved[0]
    _write_payload(tmp_path / "v.pt", _payload(net, _meta(net).to_dict(), format_version=99))
    with pytest.raises(WeightsError, match="format version 99"):
        load_weights(tmp_path / "v.pt")


def test_not_a_weights_file(tmp_path):
    _write_payload(tmp_path / "x.pt", {"a": torch.zeros(3)})
    with pytest.raises(WeightsError, match="not a pydesc weights file"):
        load_weights(tmp_path / "x.pt")


class _Evil:
    def __reduce__(self):
        return (os.system, ("echo pwned",))


def test_pickled_code_is_refused(tmp_path):
    _write_payload(tmp_path / "evil.pt", {"format": FORMAT_NAME, "x": _Evil()})
    with pytest.raises(WeightsError, match="refused"):
        load_weights(tmp_path / "evil.pt")


def test_unknown_kind(tmp_path, saved):
    net = saved[0]
    meta = _meta(net).to_dict()
    meta["kind"] = "three-step"
    _write_payload(tmp_path / "k.pt", _payload(net, meta))
    with pytest.raises(WeightsError, match="unknown network kind 'three-step'"):
        load_weights(tmp_path / "k.pt")


def test_state_dict_shape_mismatch(tmp_path, saved):
    net = saved[0]
    p = _payload(net, _meta(net).to_dict())
    p["state_dict"]["image.conv1.weight"] = torch.zeros(20, 15, 5, 5)  # 15 channels in a 12-channel net
    p["sha256"] = _digest(p["metadata"], p["state_dict"])
    _write_payload(tmp_path / "s.pt", p)
    with pytest.raises(WeightsError, match=r"shape mismatch for `image.conv1.weight`"):
        load_weights(tmp_path / "s.pt")


def test_missing_state_entry(tmp_path, saved):
    net = saved[0]
    p = _payload(net, _meta(net).to_dict())
    del p["state_dict"]["q.4.bias"]
    p["sha256"] = _digest(p["metadata"], p["state_dict"])
    _write_payload(tmp_path / "m.pt", p)
    with pytest.raises(WeightsError, match=r"missing \['q.4.bias'\]"):
        load_weights(tmp_path / "m.pt")


def test_check_compatible(saved):
    _, meta = load_weights(saved[1])
    check_compatible(meta, DescriptorConfig())
    with pytest.raises(WeightsError, match="15 channels, the network reads 12"):
        check_compatible(meta, DescriptorConfig(unknown_space=True))
    with pytest.raises(WeightsError, match="volume 'large', trained with 'standard'"):
        check_compatible(meta, DescriptorConfig(volume="large"))
    with pytest.raises(WeightsError, match="resolution 40"):
        check_compatible(meta, DescriptorConfig(resolution=40))


def test_fifteen_channel_weights_round_trip(tmp_path):
    net = _net(channels=15)
    _, meta = load_weights(save_weights(tmp_path / "w15.pt", net, _meta(net), half=True))
    assert meta.channels == 15 and meta.descriptor.unknown_space
    with pytest.raises(WeightsError, match="12 channels, the network reads 15"):
        check_compatible(meta, DescriptorConfig())


def test_int8_round_trip_is_within_half_a_step_and_fits_the_shipping_bound(tmp_path):
    torch.manual_seed(4)
    net = MultiStepQNet(12, 53, 51)
    p16 = save_weights(tmp_path / "m16.pt", net, _meta(net), half=True)
    p8 = save_weights(tmp_path / "m8.pt", net, _meta(net), int8=True)
    assert os.path.getsize(p16) > 8 * 2**20 > os.path.getsize(p8)  # why int8 exists
    loaded, meta = load_weights(p8)
    assert isinstance(loaded, MultiStepQNet) and meta == _meta(net)
    stored = torch.load(p8, weights_only=True)["state_dict"]
    for k, v in net.state_dict().items():
        got = loaded.state_dict()[k]
        assert got.dtype == torch.float32
        if stored[k].dtype == torch.int8:  # the two FC-500 matrices
            step = v.abs().amax(dim=1, keepdim=True) / 127.0
            assert torch.all((got - v).abs() <= 0.5 * step * 1.01 + 1e-6)
            assert tuple(stored[k + "@scale"].shape) == (v.shape[0],)
        else:
            torch.testing.assert_close(got, v, atol=1e-3, rtol=1e-3)
    assert sum(t.dtype == torch.int8 for t in stored.values()) == 2
    g = torch.Generator().manual_seed(2)
    images = torch.randint(0, 256, (6, 12, 60, 60), generator=g, dtype=torch.uint8)
    sv, av = torch.rand(6, 53, generator=g), torch.rand(6, 51, generator=g)
    with torch.no_grad():
        torch.testing.assert_close(
            loaded(images, sv, images, av), net(images, sv, images, av), atol=2e-2, rtol=2e-2
        )
    # A scale without its matrix, or a matrix without its scale, is a clear error.
    payload = torch.load(p8, weights_only=True)
    del payload["state_dict"]["state_image.fc1.weight@scale"]
    payload["sha256"] = _digest(payload["metadata"], payload["state_dict"])
    _write_payload(tmp_path / "bad.pt", payload)
    with pytest.raises(WeightsError, match="without a scale"):
        load_weights(tmp_path / "bad.pt")


def test_shipped_weights_load_by_name_and_evaluate(capsys):
    from pydesc.cli import main
    from pydesc.learn.weights import shipped_weights
    from pydesc.reproduce.training import run_spec

    shipped = shipped_weights()
    standard = {"bottle-isolation", "bottle-clutter", "mug-isolation", "mug-clutter", "mug-regrasp"}
    assert standard <= set(shipped), "the trained networks ship"
    for name, path in shipped.items():
        net, meta = load_weights(name)
        assert isinstance(net, TwoStepQNet | MultiStepQNet)
        spec = run_spec(name)  # every shipped file is a standard run's
        assert meta.category == spec.category
        assert meta.kind == ("multi-step" if spec.env_id.startswith("multi-step") else "two-step")
        assert meta.scenario == spec.env_id
        assert meta.descriptor.volume == spec.descriptor_volume  # LV weights say so
        assert path.stat().st_size < 8 * 2**20  # fp16 (int8 for multi-step): small enough to ship
        assert meta.provenance["config"]["env"]["category"] == spec.category
        # Each evaluates in its own scenario by name alone.
        assert main(["eval", "--weights", name, "--episodes", "1", "--no-progress"]) == 0
        assert "success" in capsys.readouterr().out


def test_an_unknown_weights_name_lists_the_shipped_ones():
    with pytest.raises(WeightsError, match="shipped weights: .*bottle-isolation"):
        load_weights("bottle-teapot")
