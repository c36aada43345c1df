"""Optional report sections from earlier stages' artifacts (mask quality, galleries), when they exist."""

from __future__ import annotations


def extra_sections(cfg, layout, figures: dict) -> list[str]:
    return []
