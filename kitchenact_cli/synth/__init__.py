"""``kitchenact synth``: a virtual kitchen that renders test material with ground truth.

One virtual camera (Kinect-like, lens distortion, tilted about 1 m above a textured
counter) sees everything: chessboard views for ``calibrate``, five views per object for
``enroll`` and sessions for ``run``. The truth formats are documented in docs/truth.md.

A second look, made apart (``kitchen_for(seed, "second")``, ``--look second``: other
counters, objects, light, camera, people, unregistered depth), lives in
:mod:`kitchenact_cli.synth.second`; docs/worlds.md compares the two.

Python use::

    from kitchenact_cli import synth
    synth.render_calibration("out/calibration", seed=1)
    synth.render_enrollment("out/enroll", seed=1)
    paths = synth.render_session("out/sessions", "coffee", seed=1, duration=45)
    truth = synth.load_truth(paths["truth"])
"""

from kitchenact_cli.synth.api import kitchen_for, render_session
from kitchenact_cli.synth.camera import CameraModel, random_camera
from kitchenact_cli.synth.objects import DISTRACTORS, FUNCTIONAL_CLASS, RECIPE_OBJECTS, SPECS
from kitchenact_cli.synth.scenario import RECIPES, SCENARIOS, parse_scenario, plan_session
from kitchenact_cli.synth.scene import Kitchen, Placement
from kitchenact_cli.synth.session import RenderedFrame, SessionRenderer
from kitchenact_cli.synth.truth import (
    CameraTruth,
    SessionTruth,
    TruthManipulation,
    TruthObject,
    TruthRemoved,
    TruthSegment,
    TruthState,
    load_camera_truth,
    load_truth,
)
from kitchenact_cli.synth.views import (
    board_corners,
    render_calibration,
    render_enrollment,
    truth_camera,
)

__all__ = [
    "DISTRACTORS",
    "FUNCTIONAL_CLASS",
    "RECIPES",
    "RECIPE_OBJECTS",
    "SCENARIOS",
    "SPECS",
    "CameraModel",
    "CameraTruth",
    "Kitchen",
    "Placement",
    "RenderedFrame",
    "SessionRenderer",
    "SessionTruth",
    "TruthManipulation",
    "TruthObject",
    "TruthRemoved",
    "TruthSegment",
    "TruthState",
    "board_corners",
    "kitchen_for",
    "load_camera_truth",
    "load_truth",
    "parse_scenario",
    "plan_session",
    "random_camera",
    "render_calibration",
    "render_enrollment",
    "render_session",
    "truth_camera",
]
