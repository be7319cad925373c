"""The progress bars of nhfmu: drawn on a terminal only."""

from __future__ import annotations


def terminal_bar(total, desc: str, unit: str, enabled: bool = True, **options):
    """A tqdm bar drawn only where stderr is a terminal: its carriage returns would fill a piped
    log (a no-op object when disabled or piped). Every progress bar of nhfmu is one of these."""
    from tqdm import tqdm

    # disable=None: tqdm's own test, off where stderr is not a terminal
    return tqdm(total=total, desc=desc, unit=unit, disable=None if enabled else True, **options)


def progress_bar(total: float, desc: str, enabled: bool = True):
    """A terminal_bar over simulated seconds."""
    return terminal_bar(
        round(total, 6),
        desc,
        "s",
        enabled,
        leave=True,
        bar_format=(
            "{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total:.0f} s [{elapsed}<{remaining}]"
        ),
    )


__all__ = ["progress_bar", "terminal_bar"]
