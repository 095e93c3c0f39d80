"""The people of the second look: skin tones, sleeves, sleeve lengths.

Many skin tones, sleeves of many colours (the counter's own among them), short sleeves
that bare the forearm.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from kitchenact_cli.synth.arm import ArmDrawing, ArmPainter, ArmPose, ArmStyle, _shade
from kitchenact_cli.synth.render import Light, View

#: BGR, very light to very dark
SKIN_TONES = [(200, 215, 240), (165, 190, 230), (130, 165, 215), (100, 135, 190),
              (75, 105, 155), (50, 75, 115), (38, 55, 85)]
SLEEVES = [(30, 30, 32), (240, 240, 238), (200, 120, 40), (40, 40, 170), (60, 160, 220),
           (120, 60, 130), (50, 120, 50), (140, 140, 140), (30, 90, 200), (180, 170, 40),
           (90, 60, 40), (200, 180, 230)]


def person(seed: int, counter_bgr: tuple[int, int, int]) -> tuple[ArmStyle, bool]:
    """A seed's person: ``(colours, short sleeves)``; a third wear the counter's colour."""
    rng = np.random.default_rng([seed, 9808])
    skin = SKIN_TONES[int(rng.integers(len(SKIN_TONES)))]
    if rng.uniform() < 0.3:
        sleeve = tuple(int(np.clip(c * rng.uniform(0.92, 1.08), 0, 255)) for c in counter_bgr)
    else:
        sleeve = SLEEVES[int(rng.integers(len(SLEEVES)))]
    return ArmStyle(sleeve, skin), bool(rng.uniform() < 0.35)  # type: ignore[arg-type]


class SleevePainter(ArmPainter):
    """The arm of :class:`ArmPainter`, with the forearm bare when the sleeves are short."""

    def __init__(self, view: View, light: Light, style: ArmStyle, short: bool) -> None:
        super().__init__(view, light, style)
        self.short = short
        self._part = 0

    def draw(self, img: npt.NDArray[np.uint8], pose: ArmPose) -> ArmDrawing:
        """Draw ``pose`` onto the canvas image ``img`` (in place)."""
        self._part = 0
        return super().draw(img, pose)

    def _cylinder(self, a, b, ra, rb, color, part, out, img, lit_side) -> None:
        self._part += 1
        if self.short and part == "sleeve" and self._part == 2:  # elbow to wrist: skin
            lit = self.light.shade(np.array([0.0, 0.0, 1.0]))
            color, part, ra, rb = _shade(self.style.skin, lit), "skin", ra * 0.72, rb * 0.68
        super()._cylinder(a, b, ra, rb, color, part, out, img, lit_side)
