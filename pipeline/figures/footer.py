"""The footer of every figure the project draws: the config line (study, preset and what else the figure
states) followed by the provenance line of :func:`pipeline.provenance.provenance_line`, wrapped to the figure's
width below the axes.  One owner for the text and its layout."""
from __future__ import annotations

import textwrap

from ..provenance import provenance_line

#: footer characters per inch of figure width at the footer's font size (7 pt)
CHARS_PER_INCH = 17
#: footer margin and line height in inches at 7 pt
MARGIN_IN, LINE_IN = 0.154, 0.132


def footer_text(attrs, *parts) -> str:
    """``config: study S (preset P)``, the further ``parts`` and the provenance, "; "-separated; ``attrs``: the
    global attributes of the file the figure draws (its study, preset and the commit that made it)."""
    a = dict(attrs or {})
    head = f"config: study {a.get('study', '?')} (preset {a.get('preset', '?')})"
    return "; ".join([head, *parts, provenance_line(a)])


def wrapped(fig, text: str, fontsize: float = 7.0) -> str:
    """``text`` broken into lines that fit the width of ``fig``."""
    width = int(CHARS_PER_INCH * fig.get_figwidth() * 7.0 / fontsize)
    return "\n".join(textwrap.wrap(text, width=max(width, 20)))


def draw_footer(fig, text: str, top: float = 1.0, fontsize: float = 7.0):
    """Lay the axes out (tight layout) between the footer and ``top`` (figure fraction) and draw ``text``
    wrapped below them; returns the matplotlib Text."""
    lines = wrapped(fig, text, fontsize)
    n = lines.count("\n") + 1
    bottom = (MARGIN_IN + n * LINE_IN * fontsize / 7.0) / fig.get_figheight()
    fig.tight_layout(rect=(0.0, min(bottom, 0.5), 1.0, top))
    # tight_layout leaves a placeholder layout engine behind, and savefig lays out a figure that has an engine
    # with a draw of its own before the draw it writes: one more full pass over every tick and label for
    # nothing.  The layout is done; without an engine savefig draws once, and the PNG is the same.
    fig.set_layout_engine(None)
    return fig.text(0.01, 0.01, lines, fontsize=fontsize, color="0.3", ha="left", va="bottom")
