"""Legends that hide no data: every legend of the package sits outside its axes.

A legend inside the axes ("best" included) covers whatever happens to be there at some
preset or data set: an island, a mission, a bar's interval. `legend_beside` puts it to
the right of the axes, `figure_legend` below a grid of panels; `overlaps` is the check
the tests run on the rendered figure, and `text_overlaps` the same for every text: no
title, axis label, colour-bar label or legend over another, over a colour bar or out of
the saved figure.
"""

from __future__ import annotations

from matplotlib.transforms import Bbox

#: Where `legend_beside` anchors a legend: to the right (top-aligned) or above the axes.
_SIDES = {"right": {"loc": "upper left", "bbox_to_anchor": (1.02, 1.0)},
          "above": {"loc": "lower left", "bbox_to_anchor": (0.0, 1.02), "ncol": 2}}


def legend_beside(ax, handles=None, labels=None, *, side="right", **kwargs):
    """A legend outside the data area of ``ax``: to its right, or above it.

    ``side="above"`` is for axes without a title (the figure's ``suptitle`` says what
    it shows). Save with ``bbox_inches="tight"`` or lay the figure out with
    ``tight_layout`` / ``layout="constrained"`` (both reserve the legend's room).
    """
    if side not in _SIDES:
        raise ValueError(f"legend_beside: side must be one of {sorted(_SIDES)}, not {side!r}")
    kw = _SIDES[side] | {"borderaxespad": 0.0, "fontsize": 8} | kwargs
    if handles is None:
        return ax.legend(**kw)
    return ax.legend(handles, labels, **kw)


def figure_legend(fig, handles, labels, *, ncol=None, **kwargs):
    """One legend centred below all the panels of ``fig``.

    Call after the layout (``tight_layout``): it is anchored to the lowest panel's
    bottom edge, below its tick labels, and ``bbox_inches="tight"`` keeps it.
    """
    renderer = fig.canvas.get_renderer()
    inv = fig.transFigure.inverted()
    bottom = min(inv.transform(ax.get_tightbbox(renderer).p0)[1] for ax in fig.axes)
    kw = {"loc": "upper center", "bbox_to_anchor": (0.5, bottom), "ncol": ncol or len(labels),
          "fontsize": 8, "frameon": False} | kwargs
    return fig.legend(handles, labels, **kw)


def legends_of(fig):
    """Every legend drawn on ``fig`` (figure legends and axes legends)."""
    out = list(fig.legends)
    out += [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    return out


def overlaps(fig, *, tight: bool = True) -> list[str]:
    """Legends of ``fig`` that overlap a data area or stick out of the saved figure.

    Renders ``fig`` and compares window extents: a legend must not intersect the
    data rectangle (``ax.bbox``) of any axes, colour bars included — that is where
    every data artist is drawn, clipped — and must lie inside what is saved: the
    canvas, or with ``tight`` (``savefig(bbox_inches="tight")``) the tight box of
    everything else. Returns one line per offence (empty: nothing hidden).
    """
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    if tight:
        saved = fig.get_tightbbox(renderer).transformed(fig.dpi_scale_trans)
    else:
        saved = fig.bbox
    problems = []
    for leg in legends_of(fig):
        box = leg.get_window_extent(renderer)
        name = ", ".join(t.get_text() for t in leg.get_texts())[:60]
        for ax in fig.axes:
            if Bbox.intersection(box, ax.bbox) is not None and _area(box, ax.bbox) > 0:
                problems.append(f"legend [{name}] over the data of axes '{ax.get_title()}'")
        if _area(box, saved) < 0.99 * box.width * box.height:
            problems.append(f"legend [{name}] outside the saved figure")
    return problems


def _area(a, b) -> float:
    inter = Bbox.intersection(a, b)
    return 0.0 if inter is None else max(inter.width, 0.0) * max(inter.height, 0.0)


def text_artists(fig):
    """(kind, text artist, owner) of every non-empty title and axis label of ``fig``.

    The figure's own texts (suptitle included) have owner None, each axes' titles and
    labels (a colour bar's label is its axes' y label) that axes.
    """
    figure_texts = list(fig.texts)
    if getattr(fig, "_suptitle", None) is not None and fig._suptitle not in figure_texts:
        figure_texts.append(fig._suptitle)
    found = [("figure text", t, None) for t in figure_texts]
    for ax in fig.axes:
        found += [(kind, t, ax) for kind, t in (
            ("title", ax.title), ("left title", ax._left_title),
            ("right title", ax._right_title), ("x label", ax.xaxis.label),
            ("y label", ax.yaxis.label))]
    return [(k, t, o) for k, t, o in found if t.get_text().strip()]


def _texts(fig, renderer):
    """(name, window box, owner) of every title, axis label and legend of ``fig``.

    ``owner`` is the axes a text belongs to (None for the figure's own texts): a
    title may touch its own axes' frame, not another axes (a colour bar, a panel).
    """
    out = [(f"{kind} '{t.get_text()[:50]}'", t.get_window_extent(renderer), owner)
           for kind, t, owner in text_artists(fig) if t.get_visible()]
    for leg in legends_of(fig):
        name = ", ".join(t.get_text() for t in leg.get_texts())[:50]
        out.append((f"legend [{name}]", leg.get_window_extent(renderer), None))
    return out


def text_overlaps(fig, *, tight: bool = True) -> list[str]:
    """Texts of ``fig`` that overlap another text, another axes or the saved edge.

    Titles, axis labels (a colour bar's label is its axes' label), suptitles and
    legends, rendered: two of them must not intersect, a title or label must not
    reach into the data area of an axes other than its own (a colour bar beside a map,
    the next panel), and each must lie inside what is saved (``tight``: the
    ``bbox_inches="tight"`` box). Returns one line per offence (empty: all readable).
    """
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    saved = (fig.get_tightbbox(renderer).transformed(fig.dpi_scale_trans) if tight
             else fig.bbox)
    texts = _texts(fig, renderer)
    problems = []
    for i, (name, box, _) in enumerate(texts):
        for other, obox, _ in texts[i + 1:]:
            if _area(box, obox) > 0:
                problems.append(f"{name} over {other}")
        if _area(box, saved) < 0.99 * box.width * box.height:
            problems.append(f"{name} outside the saved figure")
    for name, box, owner in texts:
        if name.startswith("legend"):
            continue  # `overlaps` checks legends against the data areas
        for ax in fig.axes:
            if ax is not owner and _area(box, ax.bbox) > 0:
                problems.append(f"{name} over the axes '{ax.get_title() or ax.get_label()}'")
    return problems
