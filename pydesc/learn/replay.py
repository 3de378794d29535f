"""A compact FIFO replay memory for batch Sarsa (Algorithm 1 of the paper, DESIGN.md §6).

A transition is ``(x, r, x′, done)`` where ``x`` is the network input of the chosen (after)state
and ``x′`` that of the next chosen one (Sarsa: the action actually taken next). An input is a few
*image references* (two-step: the grasp descriptor; multi-step: state image and action image) plus
a float vector. Images are uint8 ``(C, 60, 60)`` descriptors stored **once** in an
:class:`ImageStore` and referenced by slot (−1 = the all-zero image): a two-step episode's two
transitions share one descriptor, and a scene's episodes that pick the same grasp share it too.
The memory keeps exactly the newest ``capacity`` transitions; an image is freed when the last
transition that references it is evicted.

**Place groups** (multi-step, ``TrainConfig.grasp_targets = "greedy-observed"``): the place
transitions of one held grasp — the place taken and the places labelled in hindsight — share a
group id (:attr:`ReplayMemory.group`), and the grasp transition that led there names it as its
next state's group (:attr:`ReplayMemory.nx_group`); −1 = none. A grasp transition is older than its
group's places, so FIFO eviction never leaves it with a partial group.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["AllPlacesMemory", "ImageStore", "ReplayMemory"]

ZERO_IMAGE = -1
"""Slot value meaning "the all-zero image" (nothing held, or a place action's image)."""
NO_GROUP = -1
"""Place-group value of a transition that is in no group (or whose next state is in none)."""


class ImageStore:
    """Reference-counted uint8 images in one growable array."""

    def __init__(self, image_shape: tuple[int, ...], initial: int = 256) -> None:
        self.image_shape = tuple(int(s) for s in image_shape)
        self.data = np.zeros((max(1, initial), *self.image_shape), np.uint8)
        self.refs = np.zeros(len(self.data), np.int64)
        self._free: list[int] = list(range(len(self.data) - 1, -1, -1))

    def __len__(self) -> int:
        """Images currently stored (referenced at least once)."""
        return int(np.count_nonzero(self.refs))

    @property
    def nbytes(self) -> int:
        return int(self.data.nbytes + self.refs.nbytes)

    def add(self, image: NDArray[Any]) -> int:
        """Store an image with zero references; returns its slot."""
        if image.shape != self.image_shape or image.dtype != np.uint8:
            raise ValueError(
                f"ImageStore.add: expected a uint8 image of shape {self.image_shape}, "
                f"got {image.dtype} {image.shape}"
            )
        if not self._free:
            old = len(self.data)
            self.data = np.concatenate([self.data, np.zeros_like(self.data)])
            self.refs = np.concatenate([self.refs, np.zeros(old, np.int64)])
            self._free = list(range(2 * old - 1, old - 1, -1))
        slot = self._free.pop()
        self.data[slot] = image
        return slot

    def incref(self, slots: NDArray[np.int64]) -> None:
        s = slots[slots >= 0]
        np.add.at(self.refs, s, 1)

    def decref(self, slots: NDArray[np.int64]) -> None:
        s = slots[slots >= 0]
        np.add.at(self.refs, s, -1)
        for slot in np.unique(s):
            if self.refs[slot] == 0:
                self._free.append(int(slot))

    def gather(self, slots: NDArray[np.int64]) -> NDArray[np.uint8]:
        """Images of ``slots`` (zeros for −1), one array ``(len(slots), C, R, R)``."""
        out = self.data[np.maximum(slots, 0)]
        out[slots < 0] = 0
        return out

    def state(self) -> dict[str, Any]:
        """Checkpoint state; only slots up to the highest referenced one are stored (a fresh
        store's preallocated zeros would otherwise dominate the checkpoint)."""
        used = np.nonzero(self.refs)[0]
        high = int(used[-1]) + 1 if len(used) else 0
        return {
            "data": self.data[:high],
            "refs": self.refs,
            "free": np.asarray(self._free, np.int64),
        }

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> ImageStore:
        refs = np.asarray(state["refs"], np.int64).copy()
        data = np.asarray(state["data"], np.uint8)
        store = cls(data.shape[1:], initial=1)
        store.data = np.zeros((len(refs), *data.shape[1:]), np.uint8)
        store.data[: len(data)] = data
        store.refs = refs
        store._free = [int(s) for s in state["free"]]
        return store


class ReplayMemory:
    """The newest ``capacity`` transitions in ring arrays, images in an :class:`ImageStore`."""

    def __init__(self, capacity: int, n_images: int, vector_dim: int, image_shape: tuple[int, ...]) -> None:
        if capacity < 1:
            raise ValueError(f"invalid argument `capacity`: expected >= 1, got {capacity}")
        self.capacity = int(capacity)
        self.n_images = int(n_images)
        self.vector_dim = int(vector_dim)
        self.images = ImageStore(image_shape, initial=min(1024, capacity))
        self.x_img = np.full((capacity, n_images), ZERO_IMAGE, np.int64)
        self.x_vec = np.zeros((capacity, vector_dim), np.float32)
        self.reward = np.zeros(capacity, np.float32)
        self.done = np.ones(capacity, bool)
        self.nx_img = np.full((capacity, n_images), ZERO_IMAGE, np.int64)
        self.nx_vec = np.zeros((capacity, vector_dim), np.float32)
        self.group = np.full(capacity, NO_GROUP, np.int64)
        self.nx_group = np.full(capacity, NO_GROUP, np.int64)
        self.size = 0
        self.cursor = 0
        self.total_added = 0
        self.groups_made = 0

    def __len__(self) -> int:
        return self.size

    @property
    def nbytes(self) -> int:
        arrays = (
            self.x_img,
            self.x_vec,
            self.reward,
            self.done,
            self.nx_img,
            self.nx_vec,
            self.group,
            self.nx_group,
        )
        return self.images.nbytes + sum(a.nbytes for a in arrays)

    def new_group(self) -> int:
        """A fresh place-group id (unique over the memory's life, checkpoints included)."""
        self.groups_made += 1
        return self.groups_made - 1

    def add(
        self,
        x_img: NDArray[np.int64],
        x_vec: NDArray[np.float32],
        reward: float,
        done: bool,
        nx_img: NDArray[np.int64] | None,
        nx_vec: NDArray[np.float32] | None,
        group: int = NO_GROUP,
        nx_group: int = NO_GROUP,
    ) -> None:
        """Append one transition (image slots already in :attr:`images`), evicting the oldest;
        ``group`` / ``nx_group``: its place group and its next state's (see the module doc)."""
        i = self.cursor
        if self.size == self.capacity:  # evict
            self.images.decref(self.x_img[i])
            self.images.decref(self.nx_img[i])
        self.x_img[i] = x_img
        self.x_vec[i] = x_vec
        self.reward[i] = reward
        self.done[i] = done
        self.nx_img[i] = ZERO_IMAGE if nx_img is None else nx_img
        self.nx_vec[i] = 0.0 if nx_vec is None else nx_vec
        self.group[i] = group
        self.nx_group[i] = nx_group
        self.images.incref(self.x_img[i])
        self.images.incref(self.nx_img[i])
        self.cursor = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)
        self.total_added += 1

    def order(self) -> NDArray[np.int64]:
        """Ring indices from oldest to newest."""
        if self.size < self.capacity:
            return np.arange(self.size)
        return (np.arange(self.capacity) + self.cursor) % self.capacity

    # ------------------------------------------------------------------ checkpoint state
    def state(self) -> dict[str, Any]:
        return {
            "meta": np.array(
                [self.capacity, self.n_images, self.vector_dim, self.size, self.cursor, self.total_added]
            ),
            "groups_made": np.array([self.groups_made]),
            "group": self.group,
            "nx_group": self.nx_group,
            "x_img": self.x_img,
            "x_vec": self.x_vec,
            "reward": self.reward,
            "done": self.done,
            "nx_img": self.nx_img,
            "nx_vec": self.nx_vec,
            **{f"images_{k}": v for k, v in self.images.state().items()},
        }

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> ReplayMemory:
        capacity, n_images, vector_dim, size, cursor, total = (int(v) for v in state["meta"])
        images = ImageStore.from_state({k[7:]: state[k] for k in state if k.startswith("images_")})
        mem = cls(capacity, n_images, vector_dim, images.image_shape)
        mem.images = images
        for name in ("x_img", "x_vec", "reward", "done", "nx_img", "nx_vec"):
            setattr(mem, name, np.array(state[name], copy=True))
        if "group" in state:  # checkpoints from before place groups have none
            mem.group = np.array(state["group"], np.int64, copy=True)
            mem.nx_group = np.array(state["nx_group"], np.int64, copy=True)
            mem.groups_made = int(np.asarray(state["groups_made"]).reshape(-1)[0])
        mem.size, mem.cursor, mem.total_added = size, cursor, total
        return mem


class AllPlacesMemory:
    """The newest ``capacity`` two-step *grasp records* with hindsight place labels (ours:
    ``TrainConfig.place_labels == "all"``).

    A record is one episode's chosen grasp: its descriptor (by slot in :attr:`images`), whether the
    grasp held the object, and — if it did — the reward each of the ``n_places`` places would have
    given (``valid`` False where a place's hand hits the table). The network's grasp afterstate
    is trained toward ``γ·max`` over the valid places of the pre-round network's place values (the
    value of the greedy place that follows), every place afterstate toward its observed reward.
    """

    def __init__(self, capacity: int, n_places: int, image_shape: tuple[int, ...]) -> None:
        if capacity < 1:
            raise ValueError(f"invalid argument `capacity`: expected >= 1, got {capacity}")
        self.capacity = int(capacity)
        self.n_places = int(n_places)
        self.images = ImageStore(image_shape, initial=min(1024, capacity))
        self.image = np.full(capacity, ZERO_IMAGE, np.int64)
        self.held = np.zeros(capacity, bool)
        self.place_reward = np.zeros((capacity, n_places), np.float32)
        self.valid = np.zeros((capacity, n_places), bool)
        self.size = 0
        self.cursor = 0
        self.total_added = 0

    def __len__(self) -> int:
        return self.size

    @property
    def nbytes(self) -> int:
        arrays = (self.image, self.held, self.place_reward, self.valid)
        return self.images.nbytes + sum(a.nbytes for a in arrays)

    def add(self, image_slot: int, place_rewards: NDArray[np.float32] | None) -> None:
        """Append one grasp record (``place_rewards`` None = the grasp failed), evicting the oldest."""
        if place_rewards is not None and np.shape(place_rewards) != (self.n_places,):
            raise ValueError(
                f"AllPlacesMemory.add: expected {self.n_places} place rewards, got shape "
                f"{np.shape(place_rewards)}"
            )
        i = self.cursor
        if self.size == self.capacity:
            self.images.decref(self.image[i : i + 1])
        self.image[i] = image_slot
        self.images.incref(self.image[i : i + 1])
        if place_rewards is None:
            self.held[i] = False
            self.valid[i] = False
            self.place_reward[i] = 0.0
        else:
            rewards = np.asarray(place_rewards, np.float32)
            self.held[i] = True
            self.valid[i] = np.isfinite(rewards)
            self.place_reward[i] = np.where(self.valid[i], rewards, 0.0)
        self.cursor = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)
        self.total_added += 1

    def state(self) -> dict[str, Any]:
        return {
            "meta_all_places": np.array(
                [self.capacity, self.n_places, self.size, self.cursor, self.total_added]
            ),
            "image": self.image,
            "held": self.held,
            "place_reward": self.place_reward,
            "valid": self.valid,
            **{f"images_{k}": v for k, v in self.images.state().items()},
        }

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> AllPlacesMemory:
        if "meta_all_places" not in state:
            raise ValueError("the checkpoint's replay is not an all-places memory")
        capacity, n_places, size, cursor, total = (int(v) for v in state["meta_all_places"])
        images = ImageStore.from_state({k[7:]: state[k] for k in state if k.startswith("images_")})
        mem = cls(capacity, n_places, images.image_shape)
        mem.images = images
        for name in ("image", "held", "place_reward", "valid"):
            setattr(mem, name, np.array(state[name], copy=True))
        mem.size, mem.cursor, mem.total_added = size, cursor, total
        return mem
