"""The pieces of a static state: each region with its recognition, the step that made it and
the object it is, in one container that builds the regions (px -> counter mm).

A step of the state analysis reads the pieces and replaces some of them by new ones; a
piece is the same piece for as long as no step replaced it, so what a step learns of a
region (a still object where it stood, its colour scores) stays with it.
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from kitchenact_cli.vision.geometry import (
    PixelsToCounter,
    Region,
    region_from_mask,
    regions_from_masks,
)
from kitchenact_cli.vision.recognise import UNKNOWN, Recognition


@dataclass(slots=True, eq=False)
class Piece:
    """One region of a state and what the steps found of it.

    Attributes:
        region: its pixels.
        made_by: the name of the step that made it (``segment`` for the segmenter's).
        recognition: what it was recognised as (None before recognition).
        object_id: the tracked object it is: a still object where it stood (the
            ``settled`` step), then every piece's object once tracked.
        colour_scores: the colour separator's per-pixel scores of it, worked out once for
            both colour splits (None: not yet).
    """

    region: Region
    made_by: str
    recognition: Recognition | None = None
    object_id: str | None = None
    colour_scores: npt.NDArray[np.float32] | None = field(default=None, repr=False)

    @property
    def label(self) -> str:
        """The recognised label (``unknown`` before recognition)."""
        return UNKNOWN if self.recognition is None else self.recognition.label

    @property
    def found(self) -> Recognition:
        """The recognition, which the step asking for it needs made."""
        assert self.recognition is not None, "piece read before recognition"
        return self.recognition


class Pieces:
    """The pieces of one state, in order.

    Args:
        to_counter: px -> counter mm, for the areas of the regions built here.
        pieces: the first pieces.
    """

    def __init__(self, to_counter: PixelsToCounter | None, pieces: Iterable[Piece] = ()) -> None:
        self.to_counter = to_counter
        self._pieces = list(pieces)

    @classmethod
    def of_regions(cls, regions: Iterable[Region], to_counter: PixelsToCounter | None,
                   made_by: str = "segment",
                   found: Sequence[Recognition] | None = None) -> Pieces:
        """Pieces of the given regions (and their recognitions, when known)."""
        regions = list(regions)
        return cls(to_counter, [
            Piece(region, made_by, None if found is None else found[k])
            for k, region in enumerate(regions)])

    def __len__(self) -> int:
        return len(self._pieces)

    def __iter__(self) -> Iterator[Piece]:
        return iter(self._pieces)

    def __getitem__(self, index: int) -> Piece:
        return self._pieces[index]

    @property
    def regions(self) -> list[Region]:
        """The pieces' regions, in order."""
        return [piece.region for piece in self._pieces]

    @property
    def recognitions(self) -> list[Recognition]:
        """The pieces' recognitions, in order (all made)."""
        return [piece.found for piece in self._pieces]

    def region(self, mask: npt.NDArray[np.bool_],
               within: tuple[int, int, int, int] | None = None) -> Region:
        """The region of a full-frame mask (``within``: a box ``(x, y, w, h)`` that holds
        it, which spares the search of the whole frame).
        """
        return region_from_mask(mask, self.to_counter, within)

    def piece(self, mask: npt.NDArray[np.bool_], made_by: str,
              within: tuple[int, int, int, int] | None = None,
              recognition: Recognition | None = None) -> Piece:
        """A new piece of a full-frame mask, made by the step ``made_by``."""
        return Piece(self.region(mask, within), made_by, recognition)

    def pieces(self, masks: Sequence[npt.NDArray[np.bool_]], made_by: str,
               within: tuple[int, int, int, int] | None = None) -> list[Piece]:
        """New pieces of full-frame masks (``within`` holds them all), as :meth:`piece`
        makes each, their areas on the counter mapped in one call."""
        return [Piece(region, made_by)
                for region in regions_from_masks(masks, self.to_counter, within)]

    def replace(self, gone: Collection[int], new: Sequence[Piece]) -> None:
        """Take out the pieces at ``gone`` (indices) and add ``new`` at the end."""
        self._pieces = [p for k, p in enumerate(self._pieces) if k not in gone] + list(new)

    def expand(self, index: int, parts: Sequence[Piece]) -> None:
        """Put ``parts`` in place of the piece at ``index``."""
        self._pieces[index : index + 1] = list(parts)

    def set_all(self, pieces: Iterable[Piece]) -> None:
        """The pieces are now these, in this order."""
        self._pieces = list(pieces)

    def made_after(self, steps: Collection[str]) -> list[Piece]:
        """The pieces made by one of ``steps``."""
        return [piece for piece in self._pieces if piece.made_by in steps]
