import numpy as np

from kitchenact_cli.config import MotionConfig
from kitchenact_cli.vision.motion import MotionDetector


def scene(rng, block_x=None, gain=1.0):
    image = np.full((120, 160, 3), 120, np.float64) * gain
    image += rng.normal(0, 2, image.shape)
    if block_x is not None:
        image[40:80, block_x : block_x + 30] = (40, 40, 200)
    return np.clip(image, 0, 255).astype(np.uint8)


def run(frames, config=None):
    detector = MotionDetector(config or MotionConfig(width=80))
    return [detector.update(f) for f in frames], detector


def test_static_scene_one_static_state_and_no_motion() -> None:
    rng = np.random.default_rng(1)
    updates, _ = run([scene(rng) for _ in range(40)])
    assert not any(u.moving for u in updates)
    assert sum(u.became_static for u in updates) == 1


def test_movement_then_static_again_after_window() -> None:
    rng = np.random.default_rng(2)
    frames = [scene(rng) for _ in range(10)]
    frames += [scene(rng, block_x=5 + 6 * i) for i in range(12)]  # a block slides in
    frames += [scene(rng, block_x=71) for _ in range(30)]  # and stays
    updates, detector = run(frames)
    moving = [u.moving for u in updates]
    assert not any(moving[:10])
    assert moving[10] and moving[21]
    became = [i for i, u in enumerate(updates) if u.became_static]
    assert len(became) == 2
    # static again only once t matches t-2 ... t-16: 16 frames after the block stopped
    assert 22 + 14 <= became[1] <= 22 + 17
    assert not moving[-1]
    covered = detector.covered_mask((120, 160))
    assert covered[60, 90] and not covered[10, 150]


def test_slow_exposure_drift_is_not_motion() -> None:
    rng = np.random.default_rng(3)
    frames = [scene(rng, gain=1.0 + 0.004 * i) for i in range(60)]  # +24% over 4 s
    updates, _ = run(frames)
    assert not any(u.moving for u in updates)


def test_frames_reduced_beforehand_give_the_same_states() -> None:
    rng = np.random.default_rng(4)
    frames = [scene(rng) for _ in range(8)]
    frames += [scene(rng, block_x=5 + 6 * i) for i in range(10)]
    frames += [scene(rng, block_x=65) for _ in range(24)]
    direct, _ = run(frames)
    detector = MotionDetector(MotionConfig(width=80))
    # prepare needs no state: the reader thread reduces the frames ahead of the updates
    reduced = [detector.prepare(f) for f in frames]
    ahead = [detector.update(f, r) for f, r in zip(frames, reduced, strict=True)]
    assert ahead == direct
    assert sum(u.became_static for u in ahead) == 2


def test_the_sides_a_movement_covered_are_where_the_arm_came_in() -> None:
    rng = np.random.default_rng(5)

    def arm(reach: int) -> np.ndarray:  # an arm in from the bottom edge up to row `reach`
        image = scene(rng)
        image[reach:, 60:100] = (40, 40, 40)
        return image

    frames = [scene(rng) for _ in range(10)]
    frames += [arm(108 - 12 * i) for i in range(6)] + [arm(48 + 12 * i) for i in range(7)]
    frames += [scene(rng) for _ in range(30)]
    detector = MotionDetector(MotionConfig(width=80))
    sides = [detector.covered_sides() for frame in frames if detector.update(frame).became_static]
    assert sides == [frozenset(), frozenset({"bottom"})]
