"""The paper's equations typeset offline: matplotlib's mathtext to SVG (no TeX, no network).

`EQUATIONS` holds each equation in the paper's vector form; `equation_svg` renders one once and
keeps it (the page sends it once per panel; only the numbers below it change).
"""

from __future__ import annotations

import functools
import io
import re
import threading

import matplotlib
from matplotlib import mathtext

EQUATIONS: dict[str, tuple[str, str]] = {
    "eq2": ("Eq. 2: the DCM", r"$\xi = x + \dot{x}/\omega_0$"),
    "eq6": (
        "Eq. 6: the DCM predicted at the end of the step",
        r"$\xi_{0,i+1,es} = (\xi_{mea} - u_i)\,e^{\omega_0 (T - t)} + u_i$",
    ),
    "eq7": (
        "Eq. 7: the next footprint that brings it back",
        r"$u_{i+1,es} = \dfrac{\xi_{0,i+2} - \xi_{0,i+1,es}\,e^{\omega_0 T}}{1 - e^{\omega_0 T}}$",
    ),
    "eq8": ("Eq. 8: the step modification", r"$mod = u_{i+1,es} - u_{i+1}$"),
    "eq13": (
        "Eq. 13: the desired CoP",
        r"$u_{des} = \xi + \dfrac{K_\xi (\xi - \xi_d) - \dot{\xi}_d}{\omega_0}$",
    ),
    "timing": (
        "Timing QP (mode timing): landing and step time together",
        r"$\min_{u_T,\,\sigma,\,b}\ \|E\,z - f\|^2,\quad \sigma = e^{\omega_0 T}$",
    ),
}


_RENDERING = threading.Lock()  # matplotlib is not thread-safe; pages are built in threads


def equation_svg(key: str, fontsize_pt: float = 15.0) -> str:
    """The SVG text of `EQUATIONS[key]` (a KeyError names no equation), rendered once."""
    with _RENDERING:
        return _render(key, fontsize_pt)


@functools.cache
def _render(key: str, fontsize_pt: float) -> str:
    _, latex = EQUATIONS[key]
    buffer = io.BytesIO()
    with matplotlib.rc_context({"svg.fonttype": "path", "svg.hashsalt": key}):
        mathtext.math_to_image(
            latex,
            buffer,
            prop=matplotlib.font_manager.FontProperties(size=fontsize_pt),
            format="svg",
        )
    svg = buffer.getvalue().decode()
    # drop the XML prolog and comments: the text goes inside an HTML page
    svg = re.sub(r"<\?xml[^>]*\?>|<!DOCTYPE[^>]*>|<!--.*?-->", "", svg, flags=re.S)
    return svg.strip()
