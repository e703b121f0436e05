"""What the reports share: matplotlib without a display, figures as PNG bytes, text for the PDF's core fonts."""

import io
from typing import Any

import matplotlib

matplotlib.use("Agg")  # workers and CI have no display
import matplotlib.pyplot as plt

DPI = 110

__all__ = ["DPI", "latin", "plt", "png"]


def png(fig: Any) -> bytes:
    """A matplotlib figure as PNG bytes (the figure is closed)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def latin(text: str) -> str:
    """Text for fpdf2's core fonts (Latin-1): the few typographic characters we use are mapped, never dropped."""
    return text.replace("–", "-").replace("×", "x").replace("—", "-").encode("latin-1", "replace").decode("latin-1")
