"""The Python entry points of ``kitchenact synth`` (the CLI calls these)."""

from __future__ import annotations

from pathlib import Path

from kitchenact_cli.errors import ConfigError
from kitchenact_cli.synth.scenario import plan_session
from kitchenact_cli.synth.scene import Kitchen
from kitchenact_cli.synth.session import ProgressFn, SessionRenderer, write_session
from kitchenact_cli.synth.writers import FORMATS

_KITCHENS: dict[tuple[str, int], Kitchen] = {}
#: ``kitchenact synth --look``: the present kitchen, and one made from scratch apart
LOOKS = ("default", "second")


def kitchen_for(seed: int, look: str = "default") -> Kitchen:
    """The kitchen of a random seed and a look, built once per process (camera maps, counter, table).

    Raises:
        ConfigError: an unknown look.
    """
    if look not in LOOKS:
        raise ConfigError(f"--look {look!r}: use one of {', '.join(LOOKS)}")
    kitchen = _KITCHENS.get((look, seed))
    if kitchen is None:
        if look == "second":
            from kitchenact_cli.synth.second import SecondKitchen

            kitchen = SecondKitchen(seed)
        else:
            kitchen = Kitchen(seed)
        _KITCHENS.clear()  # one at a time: each holds a few tens of MB of canvases
        _KITCHENS[(look, seed)] = kitchen
    return kitchen


def render_session(out: Path | str, scenario: str = "coffee", seed: int = 1,
                   duration: float | None = None, fmt: str = "ros1", *, fps: float = 15.0,
                   depth_rate: float = 5.0, jpeg_quality: int = 80, mp4: bool = True,
                   mcap: bool = True, name: str | None = None,
                   progress: ProgressFn | None = None,
                   mp4_kbps: int | None = None, look: str = "default") -> dict[str, Path]:
    """Render one session: ``NAME.mp4``, ``NAME.mcap`` and ``NAME.truth.yaml`` in ``out``.

    Args:
        out: folder (created).
        scenario: ``coffee``, ``chocolate``, ``juice``, ``cereal``, ``morning``
            (coffee+cereal), ``breakfast`` (juice+chocolate+cereal) or ``a+b[+c]``.
        seed: the kitchen (same as for calibration/enrollment views) and the script.
        duration: seconds; ``None`` keeps the script's natural length.
        fmt: MCAP flavour, ``ros1``, ``ros2`` or ``foxglove``.
        fps: colour frame rate.
        depth_rate: depth images per second (0: none).
        jpeg_quality: JPEG quality of the MCAP's compressed colour images.
        mp4: write ``NAME.mp4``.
        mcap: write ``NAME.mcap`` (the truth is always written).
        name: file stem; default: the scenario with ``+`` replaced by ``_``.
        progress: called with ``(frames done, frames total)``.
        mp4_kbps: mp4 target bit rate (kbit/s); ``None``: OpenCV's default.
        look: ``default`` or ``second`` (another kitchen, made apart; docs/worlds.md).

    Returns:
        ``{"mp4": path, "mcap": path, "truth": path}`` for what was written.

    Raises:
        ConfigError: unknown scenario or format, a duration too short, bad rates.
    """
    if fmt not in FORMATS:
        raise ConfigError(f"--format {fmt!r}: use one of {', '.join(FORMATS)}")
    if fps <= 0 or depth_rate < 0 or not 1 <= jpeg_quality <= 100:
        raise ConfigError("--fps must be > 0, --depth-rate >= 0, --jpeg-quality 1-100")
    if duration is not None and duration <= 0:
        raise ConfigError(f"--duration {duration:g}: must be positive seconds")
    kitchen = kitchen_for(seed, look)
    plan = plan_session(kitchen, scenario, seed, duration)
    renderer = SessionRenderer(kitchen, plan, fps, depth_rate)
    stem = name or scenario.replace("+", "_")
    return write_session(renderer, Path(out), stem, fmt, mp4, mcap, jpeg_quality, progress,
                         mp4_kbps)
