"""The recognition API at its first import path; it lives in :mod:`kitchenact_cli.vision.recognition`."""

from kitchenact_cli.vision.recognition import *  # noqa: F403
from kitchenact_cli.vision.recognition import __all__  # noqa: F401
