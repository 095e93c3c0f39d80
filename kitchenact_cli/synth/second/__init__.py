"""The second look of ``kitchenact synth`` (``--look second``): a kitchen made apart.

Built from scratch beside the present look rather than by changing its parameters, so
the analysis can be tried on kitchens it was not tuned on: other counter tops
(:mod:`.surfaces`), other objects and packaging with several designs per label
(:mod:`.goods`), several lamps and a window, another camera and sensor
(:mod:`.kitchen`), other people (:mod:`.people`), and depth recorded unregistered, in
the depth camera's own frame (:mod:`.depth`). Scenarios, truth and file formats are
those of the present look (docs/truth.md, docs/worlds.md).
"""

from kitchenact_cli.synth.second.kitchen import SecondKitchen

__all__ = ["SecondKitchen"]
