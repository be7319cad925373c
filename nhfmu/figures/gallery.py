"""``nhfmu figures``: every selected figure's tasks mapped over a dask.distributed cluster (a
LocalCluster on this machine's cores by default, or an existing one by its scheduler address),
then each figure drawn and written (PNG + CSV), its numbers printed beside the paper's, and a
gallery page (``gallery.md``) with every picture, its caption and its numbers."""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from pathlib import Path

from ..analysis.sweep import dask_client
from ..scenarios import fmus
from ..scenarios.progress import terminal_bar
from .base import Rendered, Settings, Task
from .registry import select


def execute(tasks: Sequence[Task], scheduler=None, progress: bool = True) -> dict:
    """{task.key: its result}: serially (``scheduler`` 'serial') or on a dask cluster (None: a
    LocalCluster on this machine's cores; an address tcp://HOST:PORT; or a Client), the longest
    tasks first, with a progress bar."""
    bar = terminal_bar(len(tasks), "figures", "task", progress)
    results = {}
    try:
        if scheduler == "serial":
            for task in sorted(tasks, key=lambda t: -t.cost):
                results[task.key] = task.run()
                bar.update()
            return results
        from distributed import as_completed

        with dask_client(scheduler) as client:
            futures = {
                client.submit(t.function, *t.args, **t.kwargs, pure=False, priority=t.cost): t.key
                for t in tasks
            }
            for future in as_completed(futures):
                results[futures[future]] = future.result()
                bar.update()
    finally:
        bar.close()
    return results


def run_figures(
    out="figures",
    only: Iterable[str] | None = None,
    quick: bool = False,
    scheduler=None,
    fmu_dir=None,
    progress: bool = True,
) -> list[Rendered]:
    """Make the selected figures (all by default) in ``out``; returns what each wrote."""
    start = time.perf_counter()
    figures = select(only)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    fmu_folder = Path(fmu_dir if fmu_dir is not None else fmus.FMU_DIR).resolve()
    for N in sorted({N for fig in figures for N in fig.fmus}):  # built here, not in the workers
        fmus.ensure_fmu("column", N, fmu_folder, quiet=not progress)
    settings = Settings(quick=quick, fmu_dir=str(fmu_folder))
    tasks = {fig.number: fig.tasks(settings) for fig in figures}
    results = execute([t for group in tasks.values() for t in group], scheduler, progress)
    rendered = []
    for fig in figures:
        made = fig.render(results, settings, out)
        made.results = {t.key: results[t.key] for t in tasks[fig.number]}
        rendered.append(made)
    write_gallery(out / "gallery.md", rendered, quick, time.perf_counter() - start)
    return rendered


# --- tables and the gallery -----------------------------------------------------------------------
def _cell(text) -> str:
    return str(text).replace("|", "\\|")


def numbers_markdown(figure: Rendered) -> str:
    """The numbers of one figure as a markdown table."""
    rows = ["| quantity | paper | nhfmu | agreement |", "|---|---|---|---|"]
    for n in figure.numbers:
        rows.append(
            f"| {_cell(n.quantity)} | {_cell(n.paper or '—')} | {_cell(n.shown)} "
            f"| {_cell(n.agreement)} |"
        )
    return "\n".join(rows)


def paper_table_markdown(rendered: Sequence[Rendered]) -> str:
    """Every number the paper prints beside ours, figure by figure (the table of
    docs/reproducing-the-paper.md)."""
    rows = ["| figure | quantity | paper | nhfmu | agreement |", "|---|---|---|---|---|"]
    for figure in rendered:
        for n in figure.numbers:
            if n.reference is not None:
                rows.append(
                    f"| {figure.number} | {_cell(n.quantity)} | {_cell(n.paper)} "
                    f"| {_cell(n.shown)} | {_cell(n.agreement)} |"
                )
    return "\n".join(rows)


def numbers_text(figure: Rendered) -> str:
    """The numbers of one figure as the console shows them."""
    lines = [f"Fig. {figure.number} — {figure.title}"]
    for n in figure.numbers:
        paper = f"   (paper: {n.paper})" if n.paper else ""
        agreement = f"   [{n.agreement}]" if n.agreement else ""
        lines.append(f"  {n.quantity:58s} {n.shown}{paper}{agreement}")
    lines += [f"  -> {p}" for p in [*figure.pngs, *figure.csvs]]
    return "\n".join(lines)


def write_gallery(path: Path, rendered: Sequence[Rendered], quick: bool, seconds: float) -> Path:
    """The gallery page: the paper's numbers, then each figure with its caption and numbers."""
    kind = "quick run (coarser grids, shorter runs)" if quick else "full run"
    parts = [
        "# The paper's figures, reproduced by nhfmu",
        "",
        f"Made by `nhfmu figures{' --quick' if quick else ''}` ({kind}, {seconds:.0f} s). "
        "Each figure: its picture, its caption, its numbers beside the paper's (where the paper "
        "prints them) and the CSV files of its data.",
        "",
        "## The paper's numbers",
        "",
        paper_table_markdown(rendered),
    ]
    for figure in rendered:
        parts += ["", f"## Fig. {figure.number} — {figure.title}", ""]
        parts += [f"![Fig. {figure.number}]({png.name})" for png in figure.pngs]
        parts += ["", f"*{figure.caption}*", "", numbers_markdown(figure), ""]
        parts.append(
            "Data (written next to this page by the run): "
            + ", ".join(f"`{c.name}`" for c in figure.csvs)
        )
    path.write_text("\n".join(parts) + "\n")
    return path


__all__ = [
    "execute",
    "numbers_markdown",
    "numbers_text",
    "paper_table_markdown",
    "run_figures",
    "write_gallery",
]
