"""Complete truth files for tests that only care about some of its parts.

The one truth parser (``synth.truth.load_truth``) reads only whole files of the synth
format: a test that writes its own states or segments takes the rest from a sample's truth.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

SAMPLE_TRUTH = Path(__file__).resolve().parents[1] / "sample_videos" / "sessions" / "coffee.truth.yaml"


def truth_object(label: str, object_id: str, x_mm: float, y_mm: float, action: str
                 ) -> dict[str, Any]:
    """One true object of a state, with neutral values for what the test does not use."""
    return {"id": object_id, "label": label, "functional_class": None, "x_mm": x_mm,
            "y_mm": y_mm, "yaw_rad": 0.0, "height_mm": 0.0, "visible_px": 10_000,
            "footprint_px": [], "action": action}


def write_truth(path: Path, frames: int, states: list[dict[str, Any]] | None = None,
                segments: list[dict[str, Any]] | None = None) -> Path:
    """A truth file of ``frames`` frames with these states (``{"t": s, "objects": [...]}``,
    objects as :func:`truth_object` gives them) and segments; the rest the sample's."""
    sample = yaml.safe_load(SAMPLE_TRUTH.read_text())
    states = states or []
    objects = {o["id"]: {"label": o["label"], "functional_class": o.get("functional_class")}
               for state in states for o in state["objects"]}
    sample.update({
        "frames": frames, "objects": objects, "manipulations": [],
        "states": [{"index": k, "first_frame": 0, "last_frame": 0, "start_t": s["t"],
                    "end_t": s["t"], "objects": s["objects"], "removed": []}
                   for k, s in enumerate(states)],
        "segments": segments or [],
    })
    path.write_text(yaml.safe_dump(sample))
    return path
