"""``kitchenact synth``: a virtual kitchen that renders test material with ground truth.

One virtual camera (Kinect-like, lens distortion, tilted about 1 m above a textured
counter) sees everything: chessboard views for ``calibrate``, five views per object for
``enroll`` and sessions for ``run``. The truth formats are documented in docs/truth.md.

Python use::

    from kitchenact_cli import synth
    synth.render_calibration("out/calibration", seed=1)
    synth.render_enrollment("out/enroll", seed=1)
"""

from kitchenact_cli.synth.camera import CameraModel, random_camera
from kitchenact_cli.synth.objects import DISTRACTORS, FUNCTIONAL_CLASS, RECIPE_OBJECTS, SPECS
from kitchenact_cli.synth.scene import Kitchen, Placement
from kitchenact_cli.synth.truth import CameraTruth, load_camera_truth
from kitchenact_cli.synth.views import (
    board_corners,
    render_calibration,
    render_enrollment,
    truth_camera,
)

__all__ = [
    "DISTRACTORS",
    "FUNCTIONAL_CLASS",
    "RECIPE_OBJECTS",
    "SPECS",
    "CameraModel",
    "CameraTruth",
    "Kitchen",
    "Placement",
    "board_corners",
    "load_camera_truth",
    "random_camera",
    "render_calibration",
    "render_enrollment",
    "truth_camera",
]
