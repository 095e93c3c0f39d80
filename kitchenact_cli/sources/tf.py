"""A small transform buffer for the hand positions of a recording.

Transforms come from ``tf/tfMessage``, ``tf2_msgs/TFMessage`` (ROS 1 and ROS 2) and
``foxglove.FrameTransform(s)``. A hand is any child frame whose name contains ``hand``
(``left_hand_1``, ``/right_hand_1``; the leading ``/`` of ROS 1 names is dropped), except
as part of ``handle``. Its position at a frame's stamp is composed, link by link, through
the tf tree into the image's ``frame_id`` when the tree connects the two; otherwise it
stays in the hand transform's own parent frame, and
:class:`~kitchenact_cli.records.HandPosition.frame_id` says which. Every link uses its
sample nearest to the stamp within a tolerance; static transforms (``/tf_static``) hold
at every time.

Note: openni_tracker names the joints from the tracker's (mirrored) point of view, so its
``left_hand_1`` is the person's right hand. Names are passed on as recorded, not swapped.
"""

from __future__ import annotations

import bisect
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from kitchenact_cli.records import HandPosition
from kitchenact_cli.sources.decode import field, stamp_ns, time_ns
from kitchenact_cli.sources.rotation import rigid_matrix

HAND_MARK = "hand"


def is_hand(frame: str) -> bool:
    """Whether a tf frame is a hand: its name contains ``hand``, not as ``handle``.

    A kitchen's tf tree may well hold a drawer's or a cup's handle.
    """
    name = frame.lower()
    return HAND_MARK in name.replace("handle", "")


def _name(frame: str) -> str:
    return str(frame or "").lstrip("/")


def matrix(
    translation: Sequence[float], quaternion_xyzw: Sequence[float]
) -> npt.NDArray[np.float64]:
    """The 4x4 homogeneous matrix (float64) mapping child coordinates into the parent.

    A zero quaternion (an unset protobuf field) counts as the identity rotation.
    """
    return rigid_matrix(translation, quaternion_xyzw)


@dataclass(frozen=True, slots=True)
class StampedTransform:
    """One tf sample: ``matrix`` maps ``child`` coordinates (m) into ``parent``."""

    parent: str
    child: str
    stamp_ns: int
    matrix: npt.NDArray[np.float64]  # (4, 4)


def transforms_in(message: Any, log_ns: int = 0) -> Iterator[StampedTransform]:
    """The transforms of a tf message of any flavour.

    Args:
        message: ``tf/tfMessage``/``tf2_msgs/TFMessage`` (``transforms`` of
            TransformStamped), ``foxglove.FrameTransforms`` or one
            ``foxglove.FrameTransform``; objects or JSON dicts.
        log_ns: used as the stamp of a transform whose own stamp is 0.

    """
    items = field(message, "transforms")
    if items is None:
        items = [message]
    for item in items:
        transform = field(item, "transform")
        if transform is not None:  # geometry_msgs/TransformStamped
            parent = _name(field(field(item, "header"), "frame_id", ""))
            translation, rotation = field(transform, "translation"), field(transform, "rotation")
            stamp = stamp_ns(item)
        else:  # foxglove.FrameTransform
            parent = _name(field(item, "parent_frame_id", ""))
            translation, rotation = field(item, "translation"), field(item, "rotation")
            stamp = time_ns(field(item, "timestamp"))
        xyz = [float(field(translation, k, 0.0) or 0.0) for k in "xyz"]
        quat = [float(field(rotation, k, 0.0) or 0.0) for k in "xyzw"]
        yield StampedTransform(
            parent=parent,
            child=_name(field(item, "child_frame_id", "")),
            stamp_ns=stamp or log_ns,
            matrix=matrix(xyz, quat),
        )


class TransformBuffer:
    """Stamped transforms by child frame, looked up by nearest stamp.

    Memory stays bounded when the reader calls :meth:`prune` as time advances.
    """

    def __init__(self) -> None:
        self._stamps: dict[str, list[int]] = {}
        self._samples: dict[str, list[StampedTransform]] = {}
        self._static: dict[str, StampedTransform] = {}

    def __len__(self) -> int:
        return sum(len(s) for s in self._samples.values()) + len(self._static)

    def add(self, transform: StampedTransform, static: bool = False) -> None:
        """Store one sample (a static one replaces the child's previous static link)."""
        if not transform.child or transform.child == transform.parent:
            return
        if static:
            self._static[transform.child] = transform
            return
        stamps = self._stamps.setdefault(transform.child, [])
        samples = self._samples.setdefault(transform.child, [])
        at = bisect.bisect_right(stamps, transform.stamp_ns)
        stamps.insert(at, transform.stamp_ns)
        samples.insert(at, transform)

    def add_message(self, message: Any, log_ns: int = 0, static: bool = False) -> None:
        """Store every transform of a tf message (see :func:`transforms_in`)."""
        for transform in transforms_in(message, log_ns):
            self.add(transform, static)

    def prune(self, before_ns: int) -> None:
        """Forget samples stamped before ``before_ns``, keeping each child's newest."""
        for child, stamps in self._stamps.items():
            cut = min(bisect.bisect_left(stamps, before_ns), len(stamps) - 1)
            if cut > 0:
                del stamps[:cut]
                del self._samples[child][:cut]

    def lookup(self, child: str, at_ns: int, tolerance_ns: int) -> StampedTransform | None:
        """The link from ``child`` to its parent nearest to ``at_ns`` within tolerance."""
        child = _name(child)
        stamps = self._stamps.get(child)
        if stamps:
            at = bisect.bisect_left(stamps, at_ns)
            best = min(
                (i for i in (at - 1, at) if 0 <= i < len(stamps)),
                key=lambda i: abs(stamps[i] - at_ns),
            )
            if abs(stamps[best] - at_ns) <= tolerance_ns:
                return self._samples[child][best]
        return self._static.get(child)

    def chain(
        self, frame: str, at_ns: int, tolerance_ns: int
    ) -> dict[str, npt.NDArray[np.float64]]:
        """Every ancestor reachable from ``frame`` with the 4x4 mapping ``frame`` into it.

        The first entry is ``frame`` itself (identity), then parent, grandparent...
        """
        frame = _name(frame)
        identity = np.eye(4)  # never written to: each step makes a new matrix
        out = {frame: identity}
        current, to_current = frame, identity
        while True:
            link = self.lookup(current, at_ns, tolerance_ns)
            if link is None or link.parent in out:
                return out
            to_current = link.matrix @ to_current
            current = link.parent
            out[current] = to_current

    def between(self, source: str, target: str, at_ns: int,
                tolerance_ns: int) -> npt.NDArray[np.float64] | None:
        """The 4x4 mapping ``source`` coordinates into ``target`` at ``at_ns``, through
        their nearest common ancestor; ``None`` when the tree does not connect them."""
        source_chain = self.chain(source, at_ns, tolerance_ns)
        target_chain = self.chain(target, at_ns, tolerance_ns)
        common = next((f for f in source_chain if f in target_chain), None)
        if common is None:
            return None
        result: npt.NDArray[np.float64] = (np.linalg.inv(target_chain[common])
                                           @ source_chain[common])
        return result

    def hand_frames(self) -> list[str]:
        """Child frames whose name contains ``hand`` (not ``handle``), sorted."""
        children = set(self._stamps) | set(self._static)
        return sorted(c for c in children if is_hand(c))

    def hands(self, at_ns: int, target_frame: str, tolerance_ns: int) -> tuple[HandPosition, ...]:
        """Hand positions (m) at ``at_ns``, in ``target_frame`` where the tree connects.

        Args:
            at_ns: the image's stamp (ns).
            target_frame: the image's ``frame_id`` ("" for none).
            tolerance_ns: largest stamp difference of every link used.

        Returns:
            one :class:`HandPosition` per hand with a sample within tolerance.

        """
        target = _name(target_frame)
        target_chain = self.chain(target, at_ns, tolerance_ns) if target else {}
        found = []
        inverses: dict[str, npt.NDArray[np.float64]] = {}  # common frame -> target from it
        for hand in self.hand_frames():
            hand_chain = self.chain(hand, at_ns, tolerance_ns)
            if len(hand_chain) < 2:
                continue  # no sample of the hand's own link near this stamp
            common = next((f for f in hand_chain if f in target_chain), None)
            if common is not None:
                # target <- common <- hand
                if common not in inverses:
                    inverses[common] = np.linalg.inv(target_chain[common])
                to_target = inverses[common] @ hand_chain[common]
                xyz, frame = to_target[:3, 3], target
            else:
                parent = list(hand_chain)[1]
                xyz, frame = hand_chain[parent][:3, 3], parent
            found.append(
                HandPosition(
                    name=hand,
                    xyz=(float(xyz[0]), float(xyz[1]), float(xyz[2])),
                    frame_id=frame,
                )
            )
        return tuple(found)
