"""The page's equation panel: each equation typeset once, its numbers refreshed (`update`)."""

from __future__ import annotations

import viser

from dcm_stepping.demo.lessons.equations import LiveEquations
from dcm_stepping.demo.lessons.numbers import equation_numbers
from dcm_stepping.demo.lessons.typeset import EQUATIONS, equation_svg

INTRO = (
    "The paper's equations with the numbers of the tick shown (live, or the scrubbed instant "
    "while rewinding). Vectors are (x, y) in metres, world frame."
)


class EquationPanel:
    def __init__(self, gui: viser.GuiApi) -> None:
        gui.add_markdown(INTRO)
        self.instant = gui.add_markdown("")
        self.numbers: dict[str, viser.GuiMarkdownHandle] = {}
        for key, (title, _) in EQUATIONS.items():
            gui.add_html(f"<div><b>{title}</b><br>{equation_svg(key)}</div>")
            self.numbers[key] = gui.add_markdown("")
        self._shown = None

    def update(self, equations: LiveEquations | None, label: str) -> bool:
        """Show `equations` (None: no tick yet) under `label` ("live" or the rewind instant);
        False when they were already shown."""
        key = (id(equations), label)
        if key == self._shown:
            return False
        self._shown = key
        self.instant.content = f"**{label}**"
        for name, text in equation_numbers(equations).items():
            self.numbers[name].content = text
        return True
