"""Wording shared by the messages nhfmu prints."""

from __future__ import annotations


def counted(count: int, singular: str, plural: str | None = None) -> str:
    """``count`` with the noun that agrees with it: '1 equilibrium', '2 equilibria' (the plural
    defaults to the singular + 's')."""
    return f"{count} {singular if count == 1 else plural or singular + 's'}"
