"""Camera calibration: intrinsics from chessboard views, the counter plane, pixels <-> mm.

Frames and units used throughout:

- *pixels*: raw (distorted) image pixels, x right, y down, of an image of ``size``.
- *undistorted pixels*: the same camera with the lens distortion removed, camera matrix
  ``K`` kept (``cv2.undistortPoints(..., P=K)``).
- *board frame*: the chessboard lying on the counter, in mm, as OpenCV's solvePnP sees
  it. Origin at the board's first inner corner, x along the first board dimension (the 9
  of ``9x6``), y along the second, z = x cross y pointing into the counter, away from the
  camera (a height above the counter is -z; the 3-D helpers take and return heights).
  The first inner corner is the one next to a black corner square of the board: the
  corner ``cv2.findChessboardCorners`` starts at, and the sector-based detector's order
  is turned to match it (see :func:`find_board`), so the origin does not depend on the
  detector.
- *counter frame*: the board frame moved by ``world_transform`` (a 4x4 rigid transform,
  ``p_counter = world_transform @ p_board``, identity by default). ``pixels_to_counter``
  returns x, y in this frame.
- *camera frame*: OpenCV's optical frame (x right, y down, z forward), in metres, as the
  records module uses for hands.

The file is a ROS camera_info YAML (camera_calibration_parsers' layout) plus a
``calibration:`` and a ``table:`` section; :func:`load_calibration` and
:func:`save_calibration` read and write it.

The modules, in the order a calibration is made: ``board`` (finding the chessboard),
``intrinsics`` (camera matrix and distortion), ``planes`` (the counter plane), ``world``
(the counter frame), ``camera`` (the calibrated camera), ``file`` (reading and writing
it), ``preview`` (the preview image); ``common`` holds what they share.
"""

from kitchenact_cli.calibration.board import (
    DETECTORS,
    BoardSpec,
    View,
    collect_views,
    find_board,
    subpix_window,
)
from kitchenact_cli.calibration.camera import CameraCalibration
from kitchenact_cli.calibration.file import (
    calibration_section,
    load_calibration,
    save_calibration,
    write_png,
)
from kitchenact_cli.calibration.intrinsics import (
    MIN_VIEWS,
    IntrinsicsFit,
    calibrate_intrinsics,
    image_coverage,
)
from kitchenact_cli.calibration.planes import (
    TableFit,
    board_pose,
    fit_points,
    fit_table,
    homography_from_pose,
    load_points,
)
from kitchenact_cli.calibration.preview import draw_preview, visible_counter_box
from kitchenact_cli.calibration.world import parse_world_origin, world_transform_from_origin

__all__ = [
    "BoardSpec",
    "CameraCalibration",
    "DETECTORS",
    "IntrinsicsFit",
    "MIN_VIEWS",
    "TableFit",
    "View",
    "board_pose",
    "calibrate_intrinsics",
    "calibration_section",
    "collect_views",
    "draw_preview",
    "find_board",
    "fit_points",
    "fit_table",
    "homography_from_pose",
    "image_coverage",
    "load_calibration",
    "load_points",
    "parse_world_origin",
    "save_calibration",
    "subpix_window",
    "visible_counter_box",
    "world_transform_from_origin",
    "write_png",
]
