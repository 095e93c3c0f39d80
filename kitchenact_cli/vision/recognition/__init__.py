"""Object recognition: enrolled view models, the model file, and the 1-NN recogniser.

Modules: :mod:`.descriptors` (a region's histograms and cues), :mod:`.distances` (region to
view), :mod:`.models` (the enrolled models and their file, whose format it documents),
:mod:`.recogniser` (the nearest view, the unknown threshold). Their thresholds are
:class:`~kitchenact_cli.config.RecognitionConfig` settings.

A region is described by a :class:`Descriptor` (the rg-chromaticity histogram of the
thesis' colour-histogram method, plus the extra cues of ``colour+``) and given the label
of the nearest enrolled view; farther than the unknown threshold from every view it is
``unknown``.

Methods (``RecognitionConfig.method``):

- ``colour``: the thesis' colour-histogram method, Bhattacharyya distance between rg
  histograms (exactly ``cv2.compareHist(..., cv2.HISTCMP_BHATTACHARYYA)``).
- ``colour+``: a weighted sum of Bhattacharyya distances of a soft-binned rg histogram
  (bilinear votes, white pixels by their chromaticity: robust to another light and to
  exposure), a lightness histogram (relative to the region's own highlights, so exposure
  drift leaves it alone) and soft rg histograms of the region's core and rim (where
  colours sit on the object), plus a penalty when the region's area is far from the
  view's (mm^2 when both are calibrated, else px). Objects of one colour (white milk,
  sugar, plate; brown coffee, chocolate) differ in these.
"""

from kitchenact_cli.vision.recognition.descriptors import (
    CUES,
    EXTENDED_CUES,
    METHODS,
    Descriptor,
    DescriptorParams,
    border_distance,
    busy_share,
    describe,
    describe_many,
    elongation,
    inner_mask,
    texture_of,
)
from kitchenact_cli.vision.recognition.distances import (
    ViewTable,
    area_penalty,
    bhattacharyya_matrix,
    distance_matrix,
)
from kitchenact_cli.vision.recognition.models import (
    FORMAT,
    FORMAT_VERSION,
    MethodStats,
    ModelSet,
    ObjectModel,
    ViewModel,
    check_params,
    load_models,
    models_from_yaml,
    models_to_yaml,
    save_models,
    sidecar_path,
    write_sidecar,
)
from kitchenact_cli.vision.recognition.recogniser import (
    UNKNOWN,
    HistogramRecogniser,
    Recognition,
    default_unknown_distance,
)

__all__ = [
    "CUES",
    "Descriptor",
    "DescriptorParams",
    "EXTENDED_CUES",
    "FORMAT",
    "FORMAT_VERSION",
    "HistogramRecogniser",
    "METHODS",
    "MethodStats",
    "ModelSet",
    "ObjectModel",
    "Recognition",
    "UNKNOWN",
    "ViewModel",
    "ViewTable",
    "area_penalty",
    "bhattacharyya_matrix",
    "border_distance",
    "busy_share",
    "check_params",
    "default_unknown_distance",
    "describe",
    "describe_many",
    "distance_matrix",
    "elongation",
    "inner_mask",
    "load_models",
    "models_from_yaml",
    "models_to_yaml",
    "save_models",
    "sidecar_path",
    "texture_of",
    "write_sidecar",
]
