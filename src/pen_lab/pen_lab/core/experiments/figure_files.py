"""How every figure of the experiments is written: matplotlib on the Agg backend, the formats, the legend, the lost strip.

Every figure is written by :func:`save_figure` (the PNG always, since report.md
embeds it; ``formats`` adds SVG and PDF beside it), keeps its legend outside the
axes (:func:`legend_outside`) so that it never covers data, and draws lost points
in a strip of their own below the axes (:func:`add_lost_strip`) instead of on the
curves.  The figures themselves: :mod:`.figures` (all of them, by name).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

__all__ = [
    "FIGURE_FORMATS",
    "PNG_DPI",
    "parse_formats",
    "figure_paths",
    "save_figure",
    "legend_outside",
    "add_lost_strip",
    "ensure_dir",
]


def _plt():
    import matplotlib  # lazy: matplotlib only when drawing, and its backend chosen before pyplot

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


#: the file formats a figure can be written in (``png`` is always written)
FIGURE_FORMATS = ("png", "svg", "pdf")
#: the PNG's resolution [dots per inch]
PNG_DPI = 110


def parse_formats(value: str | Iterable[str] | None) -> tuple[str, ...]:
    """Figure formats from ``"png,svg"``, ``["png", "pdf"]`` or None, PNG first, no repeats.

    The PNG is always included (report.md embeds it); case and a leading dot are ignored.

    Raises
    ------
    ValueError
        A format that is not one of :data:`FIGURE_FORMATS`, naming it and what is allowed.
    """
    items = [value] if isinstance(value, str) else list(value or ())
    out = ["png"]
    for item in items:
        if not isinstance(item, str):
            raise ValueError(f"figure format {item!r}: allowed: {', '.join(FIGURE_FORMATS)}")
        names = [n.strip().lower().lstrip(".") for n in item.split(",")]
        if not any(names):
            raise ValueError(f"figure format {item!r}: allowed: {', '.join(FIGURE_FORMATS)}, comma-separated")
        for name in names:
            if name not in FIGURE_FORMATS:
                raise ValueError(
                    f"figure format {name!r}: allowed: {', '.join(FIGURE_FORMATS)} (comma-separated, e.g. png,svg)"
                )
            if name not in out:
                out.append(name)
    return tuple(out)


def figure_paths(path, formats: str | Iterable[str] | None = ("png",)) -> list[Path]:
    """The files :func:`save_figure` writes for ``path``: one per format, PNG first.

    A ``.png``, ``.svg`` or ``.pdf`` suffix of ``path`` is replaced by each format's (and counts
    as asked for); any other name gets the format's suffix appended.
    """
    p = Path(path)
    suffix = p.suffix.lower().lstrip(".")
    fmts = parse_formats([*([suffix] if suffix in FIGURE_FORMATS else []), *parse_formats(formats)])
    stem = p.with_suffix("") if suffix in FIGURE_FORMATS else p
    return [stem.with_name(f"{stem.name}.{f}") for f in fmts]


def save_figure(fig, path, formats: str | Iterable[str] | None = ("png",)) -> list[Path]:
    """Write ``fig`` in each of ``formats`` (the PNG always) at :func:`figure_paths`, close it.

    The PNG at :data:`PNG_DPI`; SVG and PDF are vector, with TrueType (not Type 3) fonts in the
    PDF and no creation date in either, so that the same figure gives the same bytes.

    Returns
    -------
    list of Path
        The files written, PNG first.

    Raises
    ------
    ValueError
        An unknown format (before anything is written; the figure is closed all the same).
    """
    import matplotlib  # lazy: see _plt

    plt = _plt()
    try:
        paths = figure_paths(path, formats)
        with matplotlib.rc_context({"pdf.fonttype": 42, "svg.hashsalt": "pen-hand"}):
            for p in paths:
                meta = {"CreationDate": None} if p.suffix == ".pdf" else {"Date": None} if p.suffix == ".svg" else {}
                fig.savefig(p, dpi=PNG_DPI, metadata=meta)
    finally:
        plt.close(fig)
    for ext in (".svg", ".pdf"):  # an earlier run's vector copy of the figure, in a format not asked for now
        sibling = paths[0].with_suffix(ext)
        if sibling not in paths and sibling.is_file():
            sibling.unlink()
    return paths


def legend_outside(ax, handles=None, labels=None, fontsize: float = 7, **kwargs):
    """A legend to the right of ``ax``, outside it, so that it cannot cover data.

    ``fig.tight_layout()`` afterwards makes room for it.  ``handles``/``labels`` default to the
    axes' own; extra keyword arguments go to ``ax.legend``.  Returns the legend.
    """
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    kw = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0, "fontsize": fontsize}
    kw.update(kwargs)
    return ax.legend(handles, labels, **kw)


def add_lost_strip(
    ax,
    x_lost: Sequence[float] | np.ndarray,
    label: str = "pen lost",
    height: float = 0.09,
    marker: str = "x",
    color: str = "k",
):
    """Draw the points where the pen was lost in a thin strip of their own below ``ax``.

    The strip shares ``ax``'s x axis and takes over its x label and tick labels, and its y
    label is ``label``; so a lost point never sits on a curve of ``ax``.  Call it after the
    x label is set, before ``fig.tight_layout()`` and before ``ax.twinx()`` (a twin made
    earlier would not follow ``ax`` when it shrinks).

    Parameters
    ----------
    ax : matplotlib Axes
        A subplot (made by ``plt.subplots`` or ``fig.add_subplot``).
    x_lost : sequence of float
        The x values (forcing frequencies) of the lost points; nothing is drawn if empty.
    height : float
        The strip's height as a fraction of the subplot's.

    Returns
    -------
    matplotlib Axes or None
        The strip, or None when ``x_lost`` is empty.
    """
    xs = np.asarray(x_lost, dtype=float).ravel()
    if xs.size == 0:
        return None
    fig = ax.figure
    gs = ax.get_subplotspec().subgridspec(2, 1, height_ratios=[1.0 - height, height], hspace=0.06)
    ax.set_subplotspec(gs[0])
    strip = fig.add_subplot(gs[1], sharex=ax)
    strip.plot(xs, np.full(xs.size, 0.5), ls="none", marker=marker, color=color, ms=6, mew=1.4)
    strip.set_ylim(0.0, 1.0)
    strip.set_yticks([])
    strip.set_ylabel(label, rotation=0, ha="right", va="center", fontsize=8)
    strip.grid(alpha=0.3, axis="x")
    strip.set_xlabel(ax.get_xlabel())
    ax.set_xlabel("")
    ax.tick_params(labelbottom=False)
    return strip


def ensure_dir(path) -> Path:
    """``path`` as a Path, created with its parents if missing."""
    p = Path(path)
    p.mkdir(parents=True, exist_ok=True)
    return p
