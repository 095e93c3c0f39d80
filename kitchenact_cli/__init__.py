"""kitchenact: batch analysis of recorded kitchen-counter sessions.

Finds the objects on the counter, recognises them by colour, places them in mm through the
camera's homography, labels what the person did to each (ADD, REMOVE, MOVE, UNCHANGED) and
scores which breakfast activity is under way.
"""

from kitchenact_cli.errors import (
    CalibrationError,
    ConfigError,
    KitchenactError,
    ModelError,
    SourceError,
)
from kitchenact_cli.records import Frame, HandPosition, SourceInfo, TopicInfo
from kitchenact_cli.sources import SourceOptions, open_source

__version__ = "0.1.0"

__all__ = [
    "CalibrationError",
    "ConfigError",
    "Frame",
    "HandPosition",
    "KitchenactError",
    "ModelError",
    "SourceError",
    "SourceInfo",
    "SourceOptions",
    "TopicInfo",
    "__version__",
    "open_source",
]
