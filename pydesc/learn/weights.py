"""Trained-weights files: one ``.pt`` file per network, with everything needed to use it elsewhere.

**Format (a decision).** A torch zip archive (``torch.save``) holding one dict of plain values::

    {"format": "pydesc-weights", "format_version": 1,
     "metadata": {...JSON-compatible...}, "state_dict": {name: tensor}, "sha256": "..."}

Why torch's format rather than an ``.npz``: torch is already a dependency of everything that can use
the weights, tensors keep their dtype and shape without a side table, and ``torch.load(...,
weights_only=True)`` unpickles only tensors and plain containers (no code execution; a file that
asks for anything else is rejected). Why the extra SHA-256: the zip container does not reliably
detect a flipped byte inside a stored tensor, and a silently corrupted network is the worst
outcome; the digest covers the metadata (canonical JSON) and every tensor's bytes, in key order.

``half=True`` stores floating tensors as float16 (about half the size); loading casts back to
float32. ``int8=True`` (for shipping the two-branch multi-step network, 14 MiB in float16) also
stores each large matrix (:data:`INT8_MIN_ELEMENTS` entries or more: the image branches' first
FC layers, 97 % of the parameters) as int8 with a float32 scale per output row (symmetric, round
to nearest: entry error ≤ half a step, ~0.4 % of the row's largest weight), under ``<name>`` and
``<name>@scale``; loading multiplies it back.

``metadata`` is :class:`WeightsMetadata`: network kind, channels, vector sizes, the descriptor
configuration the network was trained on, category, scenario and free provenance. Every failure
to read or check a file raises :class:`WeightsError` (a ``ValueError``) whose message names the
file and says what is wrong.

**Shipped weights.** Trained fp16 networks (int8 for the multi-step one) ship in
``pydesc/assets/weights/<name>.pt``
(:func:`shipped_weights`); :func:`load_weights` accepts such a name wherever a path is expected,
so ``pydesc eval --weights bottle-clutter`` and ``pydesc plan ... --weights mug-clutter`` work
without training first. How each was trained is in its metadata's provenance and in README.md.
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
import pickle
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import torch
from torch import nn

from pydesc.files import write_bytes_atomic
from pydesc.geometry import DescriptorConfig
from pydesc.learn.networks import MultiStepQNet, TwoStepQNet

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "INT8_MIN_ELEMENTS",
    "NETWORK_KINDS",
    "WeightsError",
    "WeightsMetadata",
    "average_networks",
    "check_compatible",
    "descriptor_from_dict",
    "load_weights",
    "resolve_weights",
    "save_weights",
    "shipped_weights",
    "weights_sha256",
]

INT8_MIN_ELEMENTS = 1_000_000
"""With ``int8=True``, matrices at least this large are stored as int8 (see the module docstring)."""
SCALE_SUFFIX = "@scale"

SHIPPED_DIR = Path(__file__).resolve().parent.parent / "assets" / "weights"
"""Where the package's trained weights live."""


def average_networks(nets: list[nn.Module]) -> nn.Module:
    """A copy of the last of ``nets`` whose floating-point weights are the elementwise mean of
    all of theirs, computed in float32 (the Q-networks have no batch statistics, so the mean is
    a network as it stands). Used by ``export="mean-of-last"`` and
    ``benchmarks/checkpoint_networks.py --average``. Raises :class:`WeightsError` for no network
    or networks of different shapes."""
    if not nets:
        raise WeightsError("average_networks: no network to average")
    states = [net.state_dict() for net in nets]
    shapes = {k: v.shape for k, v in states[-1].items()}
    for i, st in enumerate(states[:-1]):
        if {k: v.shape for k, v in st.items()} != shapes:
            raise WeightsError(f"average_networks: network {i} has other weights than the last one")
    mean = {
        k: torch.stack([st[k].float() for st in states]).mean(0).to(v.dtype) if v.is_floating_point() else v
        for k, v in states[-1].items()
    }
    averaged = copy.deepcopy(nets[-1])
    averaged.load_state_dict(mean)
    return averaged


def shipped_weights() -> dict[str, Path]:
    """Name → file of every weights file shipped with the package (``pydesc/assets/weights``)."""
    return {p.stem: p for p in sorted(SHIPPED_DIR.glob("*.pt"))} if SHIPPED_DIR.is_dir() else {}


def resolve_weights(path: str | os.PathLike[str]) -> Path:
    """``path`` itself if it is a file, else the shipped weights of that name; otherwise
    :class:`WeightsError` listing the shipped names."""
    p = Path(path)
    if p.is_file():
        return p
    shipped = shipped_weights()
    if str(path) in shipped:
        return shipped[str(path)]
    raise WeightsError(
        f"weights file {str(path)!r} does not exist (shipped weights: {sorted(shipped) or 'none'})"
    )


def weights_sha256(path: str | os.PathLike[str]) -> str:
    """SHA-256 of the bytes of a weights file (or shipped name): the fingerprint by which saved
    evaluations are matched to the file that made them."""
    return hashlib.sha256(resolve_weights(path).read_bytes()).hexdigest()


FORMAT_NAME = "pydesc-weights"
FORMAT_VERSION = 1
"""Bumped whenever the layout of the file changes; loading refuses other versions."""

NETWORK_KINDS = ("two-step", "multi-step")


class WeightsError(ValueError):
    """A weights file that cannot be used: missing, corrupt, of another format or network."""


@dataclass(frozen=True)
class WeightsMetadata:
    """What a weights file says about its network (build one with :meth:`for_network`)."""

    kind: str
    """``"two-step"`` (:class:`TwoStepQNet`) or ``"multi-step"`` (:class:`MultiStepQNet`)."""
    channels: int
    """Descriptor channels the network reads: 12, or 15 with unknown space."""
    vector_dims: dict[str, int]
    """Two-step: ``{"vector_dim": 44}``; multi-step: ``{"state_dim": 53, "action_dim": 51}``."""
    descriptor: DescriptorConfig
    """The descriptor configuration of the training run (volume, resolution, unknown space)."""
    category: str = ""
    """Object category trained on (``"bottle"``, ``"mug"``)."""
    scenario: str = ""
    """Training scenario (``"isolation"``, ``"clutter"``)."""
    provenance: dict[str, Any] = field(default_factory=dict)
    """Free JSON-compatible facts about the run: git commit, seed, rounds, date, metrics."""

    @classmethod
    def for_network(
        cls,
        net: nn.Module,
        descriptor: DescriptorConfig = DescriptorConfig(),
        category: str = "",
        scenario: str = "",
        provenance: dict[str, Any] | None = None,
    ) -> WeightsMetadata:
        """Metadata whose kind, channels and vector sizes are read off ``net``."""
        kind, channels, dims = _describe_network(net)
        return cls(kind, channels, dims, descriptor, category, scenario, dict(provenance or {}))

    def to_dict(self) -> dict[str, Any]:
        """JSON-compatible dict (descriptor as a dict with lists for tuples)."""
        d = asdict(self)
        d["descriptor"] = json.loads(json.dumps(asdict(self.descriptor)))
        return d


# ----------------------------------------------------------------------------- networks


def _describe_network(net: nn.Module) -> tuple[str, int, dict[str, int]]:
    if isinstance(net, TwoStepQNet):
        return "two-step", net.channels, {"vector_dim": net.vector_dim}
    if isinstance(net, MultiStepQNet):
        return "multi-step", net.channels, {"state_dim": net.state_dim, "action_dim": net.action_dim}
    raise WeightsError(f"save_weights: unsupported network type {type(net).__name__}")


def _build_network(kind: str, channels: int, dims: dict[str, int], where: str) -> nn.Module:
    try:
        if kind == "two-step":
            return TwoStepQNet(channels, dims["vector_dim"])
        return MultiStepQNet(channels, dims["state_dim"], dims["action_dim"])
    except (KeyError, TypeError, ValueError) as exc:
        raise WeightsError(f"{where}: vector sizes {dims!r} do not fit a {kind} network ({exc})") from None


# ----------------------------------------------------------------------------- integrity


def _digest(metadata: dict[str, Any], state: dict[str, torch.Tensor]) -> str:
    h = hashlib.sha256(json.dumps(metadata, sort_keys=True).encode())
    for name in sorted(state):
        t = state[name].contiguous()
        h.update(f"{name}|{t.dtype}|{tuple(t.shape)}|".encode())
        h.update(t.view(torch.uint8).numpy().tobytes() if t.numel() else b"")
    return h.hexdigest()


def descriptor_from_dict(d: Any, where: str = "descriptor") -> DescriptorConfig:
    """:class:`DescriptorConfig` from its :meth:`WeightsMetadata.to_dict` form."""
    if not isinstance(d, dict):
        raise WeightsError(f"{where}: the descriptor configuration is not a dict")
    known = {f.name for f in fields(DescriptorConfig)}
    unknown = sorted(set(d) - known)
    if unknown:
        raise WeightsError(f"{where}: unknown descriptor settings {unknown}")
    values: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
    try:
        config = DescriptorConfig(**values)
        config.bounds  # noqa: B018 (validates the volume name)
    except (TypeError, ValueError) as exc:
        raise WeightsError(f"{where}: invalid descriptor configuration ({exc})") from None
    return config


# ----------------------------------------------------------------------------- save


def save_weights(
    path: str | os.PathLike[str],
    net: nn.Module,
    metadata: WeightsMetadata,
    *,
    half: bool = False,
    int8: bool = False,
) -> Path:
    """Write ``net``'s weights and ``metadata`` to ``path`` atomically (temp file + ``os.replace``,
    so a crash never leaves a half-written file under the final name). ``half`` stores floating
    tensors as float16; ``int8`` also stores large matrices as int8 with per-row scales (module
    docstring). Returns the path. Raises :class:`WeightsError` when ``metadata`` does not
    describe ``net`` or is not JSON-compatible."""
    path = Path(path)
    kind, channels, dims = _describe_network(net)
    if (metadata.kind, metadata.channels, dict(metadata.vector_dims)) != (kind, channels, dims):
        raise WeightsError(
            f"save_weights: metadata says {metadata.kind} / {metadata.channels} channels / "
            f"{metadata.vector_dims}, the network is {kind} / {channels} channels / {dims}"
        )
    if metadata.descriptor.channels != channels:
        raise WeightsError(
            f"save_weights: the descriptor configuration gives {metadata.descriptor.channels} channels, "
            f"the network reads {channels}"
        )
    meta = metadata.to_dict()
    try:
        meta = json.loads(json.dumps(meta))  # provenance must survive JSON (it ends up in plans)
    except (TypeError, ValueError) as exc:
        raise WeightsError(f"save_weights: metadata is not JSON-compatible ({exc})") from None
    state = {}
    for name, t in net.state_dict().items():
        t = t.detach().cpu().contiguous()
        if int8 and t.is_floating_point() and t.ndim == 2 and t.numel() >= INT8_MIN_ELEMENTS:
            scale = t.abs().amax(dim=1).clamp(min=1e-12).float() / 127.0
            state[name] = torch.round(t.float() / scale[:, None]).clamp(-127, 127).to(torch.int8)
            state[name + SCALE_SUFFIX] = scale  # float32: the bound stays half a step
            continue
        state[name] = t.half() if (half or int8) and t.is_floating_point() else t.clone()
    payload = {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "metadata": meta,
        "state_dict": state,
        "sha256": _digest(meta, state),
    }
    return write_bytes_atomic(path, lambda f: torch.save(payload, f))


# ----------------------------------------------------------------------------- load


def _read_payload(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise WeightsError(f"weights file {str(path)!r} does not exist")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        # weights_only refuses anything but tensors and plain containers: such a file is not ours.
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "unpickling refused"
        raise WeightsError(
            f"weights file {str(path)!r} holds objects other than tensors and plain values, or is "
            f"corrupt; refused without running them ({first[:160]})"
        ) from None
    except Exception as exc:  # torch raises RuntimeError, UnpicklingError, EOFError, zip errors ...
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise WeightsError(f"weights file {str(path)!r} is truncated or corrupt ({first[:200]})") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT_NAME:
        raise WeightsError(f"weights file {str(path)!r} is not a pydesc weights file")
    version = payload.get("format_version")
    if version != FORMAT_VERSION:
        raise WeightsError(
            f"weights file {str(path)!r} has format version {version!r}; this pydesc reads version "
            f"{FORMAT_VERSION}"
        )
    for key, kind in (("metadata", dict), ("state_dict", dict), ("sha256", str)):
        if not isinstance(payload.get(key), kind):
            raise WeightsError(f"weights file {str(path)!r} is corrupt: `{key}` is missing or malformed")
    if not all(isinstance(t, torch.Tensor) for t in payload["state_dict"].values()):
        raise WeightsError(f"weights file {str(path)!r} is corrupt: the state dict holds non-tensors")
    if _digest(payload["metadata"], payload["state_dict"]) != payload["sha256"]:
        raise WeightsError(f"weights file {str(path)!r} is corrupt: checksum mismatch")
    return payload


def _metadata_from_dict(meta: dict[str, Any], where: str) -> WeightsMetadata:
    kind = meta.get("kind")
    if kind not in NETWORK_KINDS:
        raise WeightsError(f"{where}: unknown network kind {kind!r}; expected one of {list(NETWORK_KINDS)}")
    channels, dims = meta.get("channels"), meta.get("vector_dims")
    if not isinstance(channels, int) or not isinstance(dims, dict):
        raise WeightsError(f"{where}: `channels` or `vector_dims` is missing or malformed")
    descriptor = descriptor_from_dict(meta.get("descriptor"), where)
    if descriptor.channels != channels:
        raise WeightsError(
            f"{where}: the descriptor configuration gives {descriptor.channels} channels, "
            f"the network reads {channels}"
        )
    provenance = meta.get("provenance", {})
    return WeightsMetadata(
        kind,
        channels,
        {str(k): int(v) for k, v in dims.items()},
        descriptor,
        str(meta.get("category", "")),
        str(meta.get("scenario", "")),
        dict(provenance) if isinstance(provenance, dict) else {},
    )


def _dequantize(state: dict[str, torch.Tensor], where: str) -> dict[str, torch.Tensor]:
    """Int8 matrices (``int8=True`` files) back to float32; other entries unchanged."""
    out = {k: v for k, v in state.items() if not k.endswith(SCALE_SUFFIX)}
    for key in (k for k in state if k.endswith(SCALE_SUFFIX)):
        name, scale = key[: -len(SCALE_SUFFIX)], state[key]
        q = out.get(name)
        if q is None or q.dtype != torch.int8 or q.ndim != 2 or tuple(scale.shape) != (q.shape[0],):
            raise WeightsError(f"{where}: int8 entry `{name}` does not match its scale `{key}`")
        out[name] = q.float() * scale.float()[:, None]
    stray = sorted(k for k, v in out.items() if v.dtype == torch.int8)
    if stray:
        raise WeightsError(f"{where}: int8 entries without a scale: {stray}")
    return out


def _load_state(net: nn.Module, state: dict[str, torch.Tensor], where: str) -> None:
    state = _dequantize(state, where)
    expected = net.state_dict()
    missing = sorted(set(expected) - set(state))
    extra = sorted(set(state) - set(expected))
    if missing or extra:
        raise WeightsError(
            f"{where}: state dict does not fit the network (missing {missing}, unexpected {extra})"
        )
    for name, want in expected.items():
        if tuple(state[name].shape) != tuple(want.shape):
            raise WeightsError(
                f"{where}: state dict shape mismatch for `{name}`: file {tuple(state[name].shape)}, "
                f"network {tuple(want.shape)}"
            )
    # Floating tensors back to the network's dtype (float32): fp16 files load as float32.
    net.load_state_dict({k: v.to(expected[k].dtype) for k, v in state.items()})


def load_weights(path: str | os.PathLike[str]) -> tuple[nn.Module, WeightsMetadata]:
    """The network (float32, eval mode) and metadata stored in ``path``; :class:`WeightsError`
    for a missing, truncated or corrupt file, another format version, an unknown network kind or a
    state dict that does not fit the network the metadata describes. ``path`` may also be the
    name of shipped weights (:func:`shipped_weights`)."""
    path = resolve_weights(path)
    where = f"weights file {str(path)!r}"
    payload = _read_payload(path)
    metadata = _metadata_from_dict(payload["metadata"], where)
    net = _build_network(metadata.kind, metadata.channels, metadata.vector_dims, where)
    _load_state(net, payload["state_dict"], where)
    net.eval()
    return net, metadata


def check_compatible(metadata: WeightsMetadata, descriptor: DescriptorConfig) -> None:
    """:class:`WeightsError` unless descriptors rendered with ``descriptor`` are what the network of
    ``metadata`` was trained on (volume, resolution, channel count, ball cut)."""
    trained = metadata.descriptor
    problems = []
    if descriptor.channels != metadata.channels:
        problems.append(f"{descriptor.channels} channels, the network reads {metadata.channels}")
    for name in ("volume", "resolution", "ball_radius_m"):
        have, want = getattr(descriptor, name), getattr(trained, name)
        if have != want:
            problems.append(f"{name} {have!r}, trained with {want!r}")
    if problems:
        raise WeightsError("weights incompatible with the descriptor configuration: " + "; ".join(problems))
