"""Object categories as data: height ranges and mass rules (DESIGN.md §1).

A category is a name plus the numbers that make an object of it physical. New categories (bowls,
cans, ...) are added with :func:`register_category`; nothing else in pydesc switches on the name.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["CATEGORIES", "Category", "UnknownCategoryError", "get_category", "register_category"]


class UnknownCategoryError(ValueError):
    """A category name that is not registered."""


@dataclass(frozen=True)
class Category:
    """Physical constants of one object category."""

    name: str
    """Category name, e.g. ``"mug"``."""
    height_range_m: tuple[float, float]
    """Per-episode uniform height rescale range, metres (paper: bottles 0.10–0.20, mugs 0.06–0.12)."""
    density_kg_m3: float
    """Density applied to the watertight solid volume, kg/m³ (mug: ceramic ≈ 1900; bottle: ≈ 500, as
    if part-filled)."""
    mass_range_kg: tuple[float, float]
    """The mass from density is clamped into this range, kg."""

    def mass_kg(self, volume_m3: float) -> float:
        """Mass of a solid of ``volume_m3`` [m³]: density × volume, clamped to ``mass_range_kg``."""
        lo, hi = self.mass_range_kg
        return float(min(max(self.density_kg_m3 * volume_m3, lo), hi))


CATEGORIES: dict[str, Category] = {
    "mug": Category("mug", (0.06, 0.12), 1900.0, (0.15, 0.45)),
    "bottle": Category("bottle", (0.10, 0.20), 500.0, (0.10, 0.50)),
}


def get_category(name: str) -> Category:
    """The registered category ``name``; :class:`UnknownCategoryError` naming the known ones otherwise."""
    try:
        return CATEGORIES[name]
    except (KeyError, TypeError):
        known = ", ".join(sorted(CATEGORIES))
        raise UnknownCategoryError(f"unknown object category {name!r}; known categories: {known}") from None


def register_category(category: Category) -> None:
    """Adds (or replaces) a category so that imported meshes and scenes can use it."""
    lo, hi = category.height_range_m
    if not 0.0 < lo <= hi:
        raise ValueError(f"category {category.name!r}: height_range_m must satisfy 0 < lo <= hi")
    mlo, mhi = category.mass_range_kg
    if not 0.0 < mlo <= mhi or category.density_kg_m3 <= 0.0:
        raise ValueError(f"category {category.name!r}: density and mass range must be positive")
    CATEGORIES[category.name] = category
