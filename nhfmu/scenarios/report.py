"""The scenarios' printed summaries: titled blocks of figures of merit."""

from __future__ import annotations

import textwrap


def block(title: str, items: dict, note: str = "") -> str:
    """A titled block of ``items`` ({label: value}), floats to 6 significant digits, with ``note``
    (what the block is) under the title; it prints after an empty line."""
    lines = [f"\n== {title}"]
    if note:
        lines.append(textwrap.fill(note, width=98, initial_indent="   ", subsequent_indent="   "))
    for key, value in items.items():
        lines.append(
            f"  {key:38s} {value:.6g}" if isinstance(value, float) else f"  {key:38s} {value}"
        )
    return "\n".join(lines)


def figure_lines(summary: dict) -> list[str]:
    """Where a scenario's figures went (``summary['figures']``)."""
    return [f"  figure: {f}" for f in summary["figures"]]


__all__ = ["block", "figure_lines"]
