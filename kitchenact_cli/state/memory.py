"""What the analysis of a static state keeps of the states before it.

One object for the whole session: the last state's objects (their regions, the snapshot
they were seen in), the objects kept behind others, the tracked objects, the lifted test's
findings through the movement since, and the sides the session's arms come in from.
:meth:`StateMemory.advance` moves it on to a new state, all of it at once.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Collection, Iterable, Mapping

import numpy as np
import numpy.typing as npt

from kitchenact_cli.config import ActionConfig
from kitchenact_cli.state.actions import ObjectTracker
from kitchenact_cli.state.lift import LiftMemory
from kitchenact_cli.vision.geometry import Region


class StateMemory:
    """The memory of the state analysis (bounded: the last state's objects only).

    Attributes:
        tracker: the objects' ids and actions.
        regions: the last state's objects' regions, by id.
        hidden: objects kept behind what stands in front of them: their last seen region.
        partial: the objects whose region is what another in front of them leaves seen.
        snapshot: the last state's frame, BGR (None before the first state).
        lift: what the lifted test found during the movement since the last state.
        arm_sides: how many of the movements so far covered each side of the frame.
    """

    def __init__(self, actions: ActionConfig | None = None) -> None:
        self.tracker = ObjectTracker(actions)
        self.regions: dict[str, Region] = {}
        self.hidden: dict[str, Region] = {}
        self.partial: set[str] = set()
        self.snapshot: npt.NDArray[np.uint8] | None = None
        self.lift = LiftMemory()
        self.arm_sides: Counter[str] = Counter()

    @property
    def lifted(self) -> set[str]:
        """Ids of the objects found lifted since the last state."""
        return self.lift.lifted

    def last_seen(self) -> dict[str, Region]:
        """Every object's last seen region: those hidden, then the last state's."""
        return {**self.hidden, **self.regions}

    def movement_covered(self, sides: Iterable[str]) -> None:
        """A movement ended that covered these sides of the frame."""
        self.arm_sides.update(sides)

    def advance(
        self, snapshot: npt.NDArray[np.uint8], regions: Mapping[str, Region],
        hidden: Mapping[str, Region] | None = None, partial: Collection[str] = (),
    ) -> None:
        """A new state: its frame, its objects' regions (by id), those kept behind others,
        and those seen in part; the lifted test starts again.
        """
        self.snapshot = snapshot
        self.regions = dict(regions)
        self.hidden = dict(hidden or {})
        self.partial = set(partial)
        self.lift.reset()
