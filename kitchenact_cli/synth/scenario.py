"""Scenario scripts: from recipes to timed hand motions and object events.

A scenario is a name like ``coffee``, ``cereal`` or ``coffee+cereal`` (activities in a
row). ``plan_session`` turns it into :class:`Step` manipulations (bring, use, take, move,
lift-and-put-back, hover) with placements on the counter, then into keyframes of one hand
per step and pick/place events, spaced by idle gaps that leave the scene static. Every
session starts on an empty counter (the run pipeline's reference) and objects come in
from outside the view.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.errors import ConfigError
from kitchenact_cli.synth.objects import ObjectSpec
from kitchenact_cli.synth.scene import Kitchen, Placement

#: The shipped recipes (recipes/*.yaml hold the same lists for the analysis side).
RECIPES: dict[str, dict[str, list[str]]] = {
    "coffee": {"ingredients": ["coffee", "milk", "sugar"], "utensils": ["cup", "spoon"],
               "substitutes": ["glass"]},
    "chocolate": {"ingredients": ["chocolate", "milk", "sugar"], "utensils": ["glass", "spoon"],
                  "substitutes": ["cup"]},
    "juice": {"ingredients": ["juice"], "utensils": ["glass"], "substitutes": ["cup"]},
    "cereal": {"ingredients": ["cereal", "milk"], "utensils": ["bowl", "spoon"],
               "substitutes": ["plate"]},
}

#: Named scenarios besides single activities and ``a+b`` chains.
SCENARIOS = {
    "morning": ["coffee", "cereal"],
    "breakfast": ["juice", "chocolate", "cereal"],
}

CONTAINERS = ("cup", "glass", "bowl", "plate")
SPEED_MM_S = 800.0
CARRY_Z = 300.0  # hand height (mm) while travelling: above the tallest box
MIN_GAP_S = 1.5  # the motion detector needs about 16 frames of stillness
# Idle time between two activities of a continuous session: longer than the idle gap that
# ends an episode (activity.episode_gap, 6 s) and than any pause inside an activity.
EPISODE_BREAK_S = 7.0


class DurationTooShort(ConfigError):
    """The wanted duration cannot hold the scenario's steps; ``needed`` is the minimum (s)."""

    def __init__(self, message: str, needed: float) -> None:
        super().__init__(message)
        self.needed = needed


def parse_scenario(name: str) -> list[str]:
    """Activities of a scenario name.

    Raises:
        ConfigError: an unknown activity or scenario.
    """
    if name in SCENARIOS:
        return list(SCENARIOS[name])
    parts = [p.strip() for p in name.split("+") if p.strip()]
    known = sorted(RECIPES) + sorted(SCENARIOS)
    for p in parts:
        if p not in RECIPES:
            raise ConfigError(f"--scenario {name!r}: unknown activity {p!r}; use one of "
                              f"{', '.join(known)} or activities joined by '+'")
    if not parts:
        raise ConfigError("--scenario is empty; use e.g. coffee or coffee+cereal")
    return parts


@dataclass
class Step:
    """One manipulation by one hand, from entering the view to leaving it.

    Attributes:
        kind: ``bring`` (enters holding the object), ``use`` (grasps it on the counter and
            puts it down again), ``take`` (carries it out), ``hover`` (reaches over the
            scene and leaves without touching anything).
        instance: the object handled (``cup#1``), ``None`` for ``hover``.
        dest: where it is put down, ``None`` for take/hover.
        pour_into / stir_in: a container instance the object is tilted or stirred above.
        hold: seconds the object stays lifted in mid-air (put back in place).
        activity: the activity the step belongs to (``None`` for distractor handling).
        optional: may be dropped when the duration is short.
        gap_after: idle seconds after the step.
        ends_activity: the last step of an activity followed by another one: its idle gap
            is what tells the episodes apart, so a short ``--duration`` never shortens it
            below :data:`EPISODE_BREAK_S`.
    """

    kind: str
    instance: str | None
    dest: Placement | None = None
    pour_into: str | None = None
    stir_in: str | None = None
    hold: float = 0.0
    activity: str | None = None
    optional: bool = False
    hand: str = "right"
    gap_after: float = 2.0
    ends_activity: bool = False


@dataclass
class Keyframe:
    """The moving hand at one instant (renderer frame, mm).

    Attributes:
        t: time (s) from the start of the session.
        hand: palm centre, ``(3,)``.
        grip: fingers closed.
        carried: instance in the hand, or ``None``.
        tilt: tilt of the carried object (rad) towards ``tilt_dir`` (rad, counter angle).
        stir: circle radius (mm) of a stirring motion around ``hand`` (0 none).
    """

    t: float
    hand: npt.NDArray[np.float64]
    grip: bool = False
    carried: str | None = None
    tilt: float = 0.0
    tilt_dir: float = 0.0
    stir: float = 0.0


@dataclass
class Motion:
    """A step's hand path: keyframes plus the layout events it causes."""

    step: Step
    hand: str
    shoulder: npt.NDArray[np.float64]
    keys: list[Keyframe]
    events: list[tuple[float, str, str, Placement | None]] = field(default_factory=list)
    carry_yaw: float = 0.0
    helper: list[Keyframe] = field(default_factory=list)
    helper_hand: str = ""
    helper_shoulder: npt.NDArray[np.float64] | None = None

    @property
    def start(self) -> float:
        """Time (s) the hand starts moving in from outside the view."""
        return self.keys[0].t

    @property
    def end(self) -> float:
        """Time (s) the hand is back outside the view."""
        return self.keys[-1].t


@dataclass
class SessionPlan:
    """Everything needed to render a session and write its truth."""

    scenario: str
    activities: list[str]
    seed: int
    duration: float
    motions: list[Motion]
    segments: list[tuple[float, float, str]]
    labels: dict[str, str]  # instance -> label
    rest: dict[str, npt.NDArray[np.float64]]  # hand name -> (hand, shoulder) at rest
    rest_shoulder: dict[str, npt.NDArray[np.float64]]


# ---------------------------------------------------------------- placement on the counter


class PlacementError(RuntimeError):
    """The counter in view has no room left for an object."""



class Counter:
    """Free places on the counter the camera sees."""

    def __init__(self, kitchen: Kitchen, rng: np.random.Generator) -> None:
        self.kitchen = kitchen
        self.rng = rng

    def fits(self, p: Placement) -> bool:
        """The whole object (base and top) is inside the image with a margin."""
        spec = self.kitchen.specs[p.label]
        foot = p.footprint()
        pts = np.vstack([np.column_stack([foot, np.zeros(len(foot))]),
                         np.column_stack([foot, np.full(len(foot), spec.height)])])
        px = self.kitchen.camera.project(pts)
        cam = self.kitchen.camera
        m = 18
        if px[:, 0].min() < m or px[:, 1].min() < m or px[:, 0].max() > cam.width - m:
            return False
        # keep clear of the bottom band the arms come through
        return bool(px[:, 1].max() < cam.height - 60)

    @staticmethod
    def gap(a: Placement, b: Placement) -> float:
        """Smallest distance (mm) between two footprints, negative when they overlap."""
        pa, pb = a.footprint().astype(np.float32), b.footprint().astype(np.float32)
        best = np.inf
        for src, dst in ((pa, pb), (pb, pa)):
            dense = _densify(src, 3.0)
            for pt in dense:
                best = min(best, cv2.pointPolygonTest(dst, (float(pt[0]), float(pt[1])), True)
                           * -1.0)
        return float(best)

    def free(self, p: Placement, others: list[Placement], min_gap: float = 40.0) -> bool:
        """``p`` fits in view and keeps ``min_gap`` mm from every other object."""
        if not self.fits(p):
            return False
        return all(self.gap(p, o) >= min_gap for o in others if o.instance != p.instance)

    def place(self, instance: str, label: str, others: list[Placement],
              near: Placement | None = None, touching: bool = False,
              ) -> Placement:
        """A free placement, optionally near (or touching) another object."""
        spec = self.kitchen.specs[label]
        # a crowded counter: accept smaller gaps, then anywhere, before giving up
        for attempt in range(900):
            min_gap = 40.0 if attempt < 500 else (15.0 if attempt < 750 else 2.0)
            yaw = float(self.rng.uniform(-0.6, 0.6) + (np.pi / 2 if label == "spoon" else 0.0))
            if near is not None and attempt < 400:
                ang = self.rng.uniform(0, 2 * np.pi)
                dist = (self.kitchen.specs[near.label].radius + spec.radius
                        + self.rng.uniform(40, 140))
                x = near.x + dist * np.cos(ang)
                y = near.y + dist * np.sin(ang)
            else:
                # uniform in the image, not in mm: the far counter would get most objects
                cam = self.kitchen.camera
                u = self.rng.uniform(0.1, 0.9) * cam.width
                v = self.rng.uniform(0.12, 0.78) * cam.height
                x, y = cam.pixel_to_counter([[u, v]])[0]
            cand = Placement(instance, label, float(x), float(y), yaw,
                             self.kitchen.specs)
            if touching and near is not None and attempt < 400:
                cand = self._slide_to_touch(cand, near)
                if cand is None:
                    continue
                rest = [o for o in others if o.instance != near.instance]
                if self.free(cand, rest, min_gap) and self.gap(cand, near) >= -0.5:
                    return cand
                continue
            if self.free(cand, others, min_gap):
                return cand
        raise PlacementError(f"no free place on the counter for {instance}")

    def _slide_to_touch(self, cand: Placement, near: Placement) -> Placement | None:
        """Move ``cand`` along the line to ``near`` until the footprints (almost) touch."""
        vx, vy = cand.x - near.x, cand.y - near.y
        n = np.hypot(vx, vy)
        if n < 1e-6:
            return None
        ux, uy = vx / n, vy / n
        lo, hi = 0.0, n + 300.0

        def at(dist: float) -> Placement:
            return Placement(cand.instance, cand.label, near.x + ux * dist, near.y + uy * dist,
                             cand.yaw, cand.specs)

        if self.gap(at(hi), near) < 0:
            return None
        for _ in range(30):
            mid = (lo + hi) / 2
            if self.gap(at(mid), near) < 1.0:
                lo = mid
            else:
                hi = mid
        return at(hi)


def _densify(poly: npt.NDArray[np.float32], step: float) -> npt.NDArray[np.float32]:
    pts = []
    for i in range(len(poly)):
        a, b = poly[i], poly[(i + 1) % len(poly)]
        k = max(int(np.linalg.norm(b - a) / step), 1)
        for s in range(k):
            pts.append(a + (b - a) * s / k)
    return np.array(pts, np.float32)


# ---------------------------------------------------------------- scripts


class _Script:
    """Builds the step list of a scenario while tracking what stands on the counter."""

    def __init__(self, kitchen: Kitchen, rng: np.random.Generator) -> None:
        self.counter = Counter(kitchen, rng)
        self.rng = rng
        self.on: dict[str, Placement] = {}
        self.labels: dict[str, str] = {}
        self.steps: list[Step] = []
        self._count: dict[str, int] = {}
        self.needs: set[str] = set()

    def instance_of(self, label: str) -> str:
        for inst, lab in self.labels.items():
            if lab == label:
                return inst
        n = self._count.get(label, 0) + 1
        self._count[label] = n
        inst = f"{label}#{n}"
        self.labels[inst] = label
        return inst

    def _hand_for(self, p: Placement | None) -> str:
        if p is None:
            return "right" if self.rng.uniform() < 0.6 else "left"
        px = self.counter.kitchen.camera.project([[p.x, p.y, 0.0]])[0]
        return "left" if px[0] < self.counter.kitchen.camera.width * 0.42 else "right"

    def others(self, instance: str | None = None) -> list[Placement]:
        return [p for i, p in self.on.items() if i != instance]

    def bring(self, label: str, activity: str | None, near: str | None = None,
              touching: bool = False, pour_into: str | None = None,
              stir_in: str | None = None, optional: bool = False) -> str:
        inst = self.instance_of(label)
        near_p = self.on.get(near) if near else None
        while True:
            try:
                dest = self.counter.place(inst, label, self.others(inst), near_p, touching)
                break
            except PlacementError:
                # a full counter: clear away something the current activity does not need
                spare = [i for i in self.on if self.labels[i] not in self.needs and i != near]
                if not spare:
                    raise
                self.take(spare[0], activity, optional=False)
        self.steps.append(Step("bring", inst, dest, pour_into, stir_in, activity=activity,
                               optional=optional, hand=self._hand_for(dest)))
        self.on[inst] = dest
        return inst

    def use(self, inst: str, activity: str | None, pour_into: str | None = None,
            stir_in: str | None = None, stay: bool = False, near: str | None = None,
            touching: bool = False, hold: float = 0.0, optional: bool = False) -> None:
        cur = self.on[inst]
        if stay:
            dest = cur
        else:
            near_p = self.on.get(near) if near else None
            dest = self.counter.place(inst, cur.label, self.others(inst), near_p, touching)
        self.steps.append(Step("use", inst, dest, pour_into, stir_in, hold, activity=activity,
                               optional=optional, hand=self._hand_for(cur)))
        self.on[inst] = dest

    def take(self, inst: str, activity: str | None, optional: bool = False) -> None:
        cur = self.on.pop(inst)
        self.steps.append(Step("take", inst, None, activity=activity, optional=optional,
                               hand=self._hand_for(cur)))

    def hover(self, activity: str | None) -> None:
        self.steps.append(Step("hover", None, None, activity=activity, optional=True,
                               hand=self._hand_for(None)))

    def activity(self, name: str) -> None:
        rng = self.rng
        recipe = RECIPES[name]
        self.needs = set(recipe["ingredients"]) | set(recipe["utensils"]) \
            | set(recipe["substitutes"])
        utensils = [u for u in recipe["utensils"] if u != "spoon"]
        container = utensils[0]
        if rng.uniform() < 0.25:
            container = recipe["substitutes"][0]
        present = {lab: i for i, lab in self.labels.items() if i in self.on}
        cont = present.get(container)
        if cont is None:
            cont = self.bring(container, name)
        elif rng.uniform() < 0.5:
            self.use(cont, name)
        ingredients = list(recipe["ingredients"])
        rng.shuffle(ingredients)
        # People put some things down next to the container, others anywhere; at most one
        # pair per activity is left touching, so the scene is cluttered but not one blob.
        touched = False
        for ing in ingredients:
            inst = present.get(ing)
            touching = not touched and rng.uniform() < 0.3
            touched |= touching
            near = cont if touching or rng.uniform() < 0.4 else None
            if inst is None:
                if rng.uniform() < 0.7:
                    self.bring(ing, name, near=near, touching=touching, pour_into=cont)
                else:
                    inst = self.bring(ing, name, near=near, touching=touching)
                    self.use(inst, name, pour_into=cont, stay=rng.uniform() < 0.4)
            else:
                self.use(inst, name, pour_into=cont, near=near, touching=touching)
            if rng.uniform() < 0.25:
                self.hover(name)
        if "spoon" in recipe["utensils"]:
            spoon = present.get("spoon")
            touching = not touched and rng.uniform() < 0.5
            near = cont if touching or rng.uniform() < 0.5 else None
            if spoon is None:
                self.bring("spoon", name, near=near, touching=touching, stir_in=cont)
            else:
                self.use(spoon, name, stir_in=cont, near=near, touching=touching)
        # pick something up and put it back where it was (kept even in short sessions)
        choices = [i for i in self.on if self.labels[i] in recipe["ingredients"]]
        if choices and rng.uniform() < 0.7:
            self.use(str(rng.choice(choices)), name, stay=True, hold=1.0,
                     optional=rng.uniform() < 0.3)
        if rng.uniform() < 0.5:
            self.use(cont, name, optional=True)
        # clean up: one ingredient always goes, others sometimes (milk stays for later)
        taken = False
        for inst in [i for i in list(self.on) if self.labels[i] in recipe["ingredients"]]:
            if self.labels[inst] != "milk" and (not taken or rng.uniform() < 0.35):
                self.take(inst, name, optional=taken)
                taken = True

    def distractor(self) -> None:
        kitchen = self.counter.kitchen
        present = [i for i in self.on if self.labels[i] in kitchen.distractors]
        if present and self.rng.uniform() < 0.6:
            self.use(str(self.rng.choice(present)), None, optional=True)
        else:
            free = [d for d in kitchen.distractors
                    if not any(self.labels.get(i) == d for i in self.on)]
            if free:
                label = str(self.rng.choice(free))
                # a look-alike goes beside the object it resembles when that is out
                twin = kitchen.distractor_beside.get(label)
                near = next((i for i in self.on if self.labels[i] == twin), None)
                self.bring(label, None, near=near, optional=True)


def _steps_for(kitchen: Kitchen, activities: list[str], seed: int, continuous: bool):
    rng = np.random.default_rng([seed, 909, *[ord(c) for c in "+".join(activities)]])
    script = _Script(kitchen, rng)
    if continuous or rng.uniform() < 0.5:
        script.distractor()
        script.steps[-1].optional = False
    for k, name in enumerate(activities):
        start = len(script.steps)
        script.activity(name)
        if start < len(script.steps):
            script.steps[-1].gap_after = float(rng.uniform(EPISODE_BREAK_S, 10.0))
            script.steps[-1].ends_activity = k < len(activities) - 1
        if continuous and k < len(activities) - 1 and rng.uniform() < 0.7:
            script.distractor()
            script.steps[-1].gap_after = float(rng.uniform(3.0, 6.0))
    for s in script.steps:
        if s.gap_after == 2.0:
            s.gap_after = float(rng.uniform(1.6, 3.0))
    return script


# ---------------------------------------------------------------- motions


class _Mover:
    """Turns steps into timed keyframes for one hand at a time."""

    def __init__(self, kitchen: Kitchen, labels: dict[str, str], rng: np.random.Generator,
                 speed: float) -> None:
        self.kitchen = kitchen
        self.labels = labels
        self.rng = rng
        self.speed = speed
        cam = kitchen.camera
        self.entry = {
            "right": self._outside(np.array([cam.width * 0.78, cam.height - 1.0]),
                                   np.array([0.35, 1.0])),
            "left": self._outside(np.array([cam.width * 0.22, cam.height - 1.0]),
                                  np.array([-0.35, 1.0])),
        }
        self.shoulder = {}
        for side, (point, out) in self.entry.items():
            self.shoulder[side] = point + np.append(out * 330.0, 0.0) + [0, 0, 160.0]

    def _outside(self, px: npt.NDArray[np.float64], img_dir: npt.NDArray[np.float64]):
        """A hand position (mm) beyond the image edge near ``px``, and the outward direction."""
        cam = self.kitchen.camera
        edge = cam.pixel_to_counter([px])[0]
        inner = cam.pixel_to_counter([px - img_dir * 60])[0]
        out = edge - inner
        out /= max(np.linalg.norm(out), 1e-6)
        for k in range(1, 40):
            p = np.array([edge[0] + out[0] * 40 * k, edge[1] + out[1] * 40 * k, 220.0])
            ball = p + np.array([[dx, dy, dz] for dx in (-190, 190) for dy in (-190, 190)
                                 for dz in (-150, 150)])
            q = cam.project(ball)
            cam_z = cam.to_camera(ball)[:, 2]
            inside = ((q[:, 0] > -5) & (q[:, 0] < cam.width + 5) & (q[:, 1] > -5)
                      & (q[:, 1] < cam.height + 5) & (cam_z > 0))
            if not inside.any():
                return p, out
        return p, out

    def grip_point(self, p: Placement, shoulder: npt.NDArray[np.float64],
                   ) -> npt.NDArray[np.float64]:
        """Palm centre (mm) holding object ``p`` from the arm's side."""
        spec = self.kitchen.specs[p.label]
        d = np.array([p.x - shoulder[0], p.y - shoulder[1]])
        d /= max(np.linalg.norm(d), 1e-6)
        reach = 60.0 if p.label == "spoon" else _side_reach(spec)
        return np.array([p.x - d[0] * reach, p.y - d[1] * reach, spec.grip_height + 10.0])

    def travel(self, a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]) -> float:
        return float(max(np.linalg.norm(b - a) / self.speed, 0.35))

    def motion(self, step: Step, t0: float, on: dict[str, Placement]) -> Motion:
        side = step.hand
        start, out = self.entry[side]
        start = start + self.rng.normal(0, 25, 3) * [1, 1, 0.3]
        if step.kind in ("bring", "take") and step.instance is not None:
            # a carried object reaches further than the hand: start (or end) further out
            extra = self.kitchen.specs[self.labels[step.instance]].radius + 60.0
            start = start + np.append(out * extra, 0.0)
        shoulder = self.shoulder[side] + self.rng.normal(0, 30, 3) * [1, 1, 0.3]
        keys = [Keyframe(t0, start.copy())]
        events: list[tuple[float, str, str, Placement | None]] = []
        helper: tuple[list[Keyframe], str, npt.NDArray[np.float64]] | None = None
        t = t0
        carried = None
        yaw = 0.0

        def go(target, grip=False, carry=None, tilt=0.0, tilt_dir=0.0, stir=0.0, dt=None):
            nonlocal t
            dt = self.travel(keys[-1].hand, target) if dt is None else dt
            t += dt
            keys.append(Keyframe(t, np.asarray(target, np.float64), grip, carry, tilt,
                                 tilt_dir, stir))

        if step.kind == "hover":
            self._hover(on, start, go)
            return Motion(step, side, shoulder, keys, events)
        inst = step.instance
        assert inst is not None
        label = self.labels[inst]
        spec = self.kitchen.specs[label]
        if step.kind == "bring":
            carried = inst
            yaw = step.dest.yaw if step.dest is not None else 0.0
            keys[0] = Keyframe(t0, start.copy(), True, inst)
        else:
            cur = on[inst]
            grip = self.grip_point(cur, shoulder)
            go(_lifted(grip))
            go(grip + [0, 0, 40], dt=0.45)
            go(grip, dt=0.35)
            t += 0.25
            keys.append(Keyframe(t, grip.copy(), True, inst))
            events.append((t, "pick", inst, None))
            carried = inst
            yaw = cur.yaw
            go(grip + [0, 0, 90], True, inst, dt=0.45)
            if step.hold > 0:
                go(grip + [0, 0, 110], True, inst, dt=step.hold)
        if (step.pour_into or step.stir_in) is not None:
            helper = self._over_container(step, spec, carried, shoulder, side, on, keys, go)
        if step.kind == "take":
            go(start, True, carried)
            events.append((t, "gone", inst, None))
            return self._with_helper(Motion(step, side, shoulder, keys, events, yaw), helper)
        dest = step.dest
        assert dest is not None
        grip = self.grip_point(dest, shoulder)
        go(_lifted(grip), True, carried)
        go(grip + [0, 0, 30], True, carried, dt=0.45)
        go(grip, True, carried, dt=0.3)
        events.append((t, "place", inst, dest))
        t += 0.2
        keys.append(Keyframe(t, grip.copy(), False, None))
        go(grip + [0, 0, 60], dt=0.35)
        go(start)
        return self._with_helper(Motion(step, side, shoulder, keys, events, yaw), helper)

    def _hover(self, on: dict[str, Placement], start: npt.NDArray[np.float64], go) -> None:
        """A hand that comes over the counter (or an object on it) and leaves, empty."""
        objs = list(on.values())
        target = (np.array([objs[int(self.rng.integers(len(objs)))].x,
                            objs[int(self.rng.integers(len(objs)))].y, 200.0])
                  if objs else self.kitchen.camera.pixel_to_counter([[320, 240]])[0])
        target = np.array([target[0], target[1], 200.0])
        go(target)
        go(target + [30, -20, -40], dt=0.8)
        go(target + [0, 0, 0], dt=0.6)
        go(start)

    def _over_container(self, step: Step, spec, carried: str | None,
                        shoulder: npt.NDArray[np.float64], side: str,
                        on: dict[str, Placement], keys: list[Keyframe], go):
        """Pour the carried object into its container, or stir in it.

        Returns the other hand's keyframes when it steadies the container while stirring
        (else ``None``).
        """
        helper = None
        target_name = step.pour_into or step.stir_in
        assert target_name is not None
        cont = on[target_name]
        cspec = self.kitchen.specs[cont.label]
        d = np.array([cont.x - shoulder[0], cont.y - shoulder[1]])
        d /= max(np.linalg.norm(d), 1e-6)
        if step.pour_into is not None:
            # hold the object beside the container, its top over the rim, then tip it
            off = cspec.radius * 0.35 + spec.radius * 1.0 + 30
            centre = np.array([cont.x - d[0] * off, cont.y - d[1] * off])
            reach = _side_reach(spec)
            hand = np.array([centre[0] - d[0] * reach, centre[1] - d[1] * reach,
                             cspec.height + 40 + spec.grip_height])
            direction = float(np.arctan2(d[1], d[0]))
            go(_lifted(hand), True, carried)
            go(hand, True, carried, dt=0.5)
            angle = np.deg2rad(100 if spec.kind == "box" else 110)
            go(hand, True, carried, angle, direction, dt=0.9)
            go(hand + [0, 0, 8], True, carried, angle, direction, dt=float(
                self.rng.uniform(0.9, 1.5)))
            go(hand, True, carried, 0.0, direction, dt=0.8)
            go(_lifted(hand), True, carried, dt=0.45)
        else:
            hand = np.array([cont.x - d[0] * 60, cont.y - d[1] * 60, cspec.height + 95])
            direction = float(np.arctan2(d[1], d[0]))
            go(_lifted(hand), True, carried, np.deg2rad(60), direction)
            go(hand, True, carried, np.deg2rad(70), direction, dt=0.5)
            stir_start = keys[-1].t
            go(hand, True, carried, np.deg2rad(70), direction, stir=14.0,
               dt=float(self.rng.uniform(2.0, 2.8)))
            if self.rng.uniform() < 0.6:
                helper = self._steady(cont, side, stir_start, keys[-1].t)
            go(_lifted(hand), True, carried, np.deg2rad(20), direction, dt=0.5)
        return helper

    @staticmethod
    def _with_helper(motion: Motion, helper) -> Motion:
        if helper is not None:
            motion.helper, motion.helper_hand, motion.helper_shoulder = helper
        return motion

    def _steady(self, cont: Placement, side: str, t_in: float, t_out: float):
        """The other hand holds the container still while this one stirs."""
        other = "left" if side == "right" else "right"
        start, _ = self.entry[other]
        shoulder = self.shoulder[other] + self.rng.normal(0, 30, 3) * [1, 1, 0.3]
        grip = self.grip_point(cont, shoulder)
        arrive = self.travel(start, grip)
        keys = [Keyframe(t_in - arrive, start.copy()), Keyframe(t_in, grip.copy(), True),
                Keyframe(t_out, grip.copy(), True), Keyframe(t_out + arrive, start.copy())]
        return keys, other, shoulder


def _lifted(p: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """The point at carrying height."""
    return np.array([p[0], p[1], CARRY_Z])


def _side_reach(spec: ObjectSpec) -> float:
    """Palm centre distance (mm) from the object's axis when holding it by the side."""
    return spec.radius * 0.85 + 34.0


def plan_session(kitchen: Kitchen, scenario: str, seed: int, duration: float | None = None,
                 ) -> SessionPlan:
    """Script, place and time a scenario.

    Args:
        kitchen: the kitchen of the random seed (camera decides what is in view).
        scenario: ``coffee``, ``chocolate``, ``juice``, ``cereal``, ``morning``,
            ``breakfast`` or activities joined by ``+``.
        seed: chooses placements, order, substitutes, hands, gaps.
        duration: wanted length (s); idle gaps stretch, optional steps drop and motions
            speed up to meet it. ``None``: the script's natural length.

    Raises:
        ConfigError: unknown scenario, or a duration too short for its steps.
    """
    activities = parse_scenario(scenario)
    script = _steps_for(kitchen, activities, seed, len(activities) > 1)
    steps = script.steps
    lead, tail = 2.5, 2.5
    speed = SPEED_MM_S
    plan = _time(kitchen, script, steps, seed, speed, lead)
    natural = plan[-1].end + steps[-1].gap_after if plan else lead
    if duration is not None:
        if natural + tail > duration:
            steps = [s for s in steps if not s.optional]
            for s in steps:
                s.gap_after = (EPISODE_BREAK_S if s.ends_activity
                               else min(s.gap_after, 2.0 if s.gap_after < 5 else 4.0))
            plan = _time(kitchen, script, steps, seed, speed, lead)
            if plan[-1].end + tail > duration:
                speed *= 1.5
                for s in steps:
                    if not s.ends_activity:
                        s.gap_after = max(MIN_GAP_S, s.gap_after * 0.6)
                plan = _time(kitchen, script, steps, seed, speed, lead)
            need = plan[-1].end + tail
            if need > duration + 1e-6:
                raise DurationTooShort(
                    f"--duration {duration:g} s is too short for scenario {scenario!r}; it "
                    f"needs at least {np.ceil(need):.0f} s", float(np.ceil(need)))
        else:
            extra = duration - (natural + tail)
            if steps:
                per = extra / len(steps)
                for s in steps:
                    s.gap_after += per
            plan = _time(kitchen, script, steps, seed, speed, lead)
        total = float(duration)
    else:
        total = float(natural + tail) if plan else lead + tail
    segments = []
    for name in dict.fromkeys(s.activity for s in steps if s.activity):
        ms = [m for m in plan if m.step.activity == name]
        segments.append((round(ms[0].start, 3), round(ms[-1].end, 3), name))
    mover = _Mover(kitchen, script.labels, np.random.default_rng([seed, 1111]), speed)
    rest = {side: mover.entry[side][0] + [0, -80.0, -40.0] for side in ("left", "right")}
    return SessionPlan(scenario, activities, seed, total, plan, segments, dict(script.labels),
                       rest, dict(mover.shoulder))


def _time(kitchen: Kitchen, script: _Script, steps: list[Step], seed: int, speed: float,
          lead: float) -> list[Motion]:
    """Keyframes of every step in order, each starting after the previous one's gap."""
    mover = _Mover(kitchen, script.labels, np.random.default_rng([seed, 1111]), speed)
    on: dict[str, Placement] = {}
    t = lead
    motions = []
    for s in steps:
        if s.kind != "hover" and s.kind != "bring" and s.instance not in on:
            continue  # its bring was dropped
        if (s.pour_into and s.pour_into not in on) or (s.stir_in and s.stir_in not in on):
            s = Step(s.kind, s.instance, s.dest, None, None, s.hold, s.activity, s.optional,
                     s.hand, s.gap_after)
        if s.dest is not None and not Counter(kitchen, mover.rng).free(
                s.dest, [p for i, p in on.items() if i != s.instance], min_gap=-0.6):
            continue  # the place is taken in this shortened script
        m = mover.motion(s, t, on)
        motions.append(m)
        for _, kind, inst, place in m.events:
            if kind in ("pick", "gone"):
                on.pop(inst, None)
            elif kind == "place" and place is not None:
                on[inst] = place
        t = m.end + s.gap_after
    return motions
