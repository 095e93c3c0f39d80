"""The analysis of one static state: its steps (:mod:`kitchenact_cli.state.steps`) in the
order ``state.steps`` gives, over the state's pieces, with the memory of the states before.

:func:`analyse_state` is what ``run`` calls on each new static state, what the per-state
benchmark times and what the tests drive; :func:`steps_page` writes docs/steps.md from the
registry.
"""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field

from kitchenact_cli.config import REQUIRED_STATE_STEPS, AnalysisConfig, describe
from kitchenact_cli.errors import ConfigError
from kitchenact_cli.records import Frame
from kitchenact_cli.state.actions import ObjectState
from kitchenact_cli.state.memory import StateMemory
from kitchenact_cli.state.pieces import Pieces
from kitchenact_cli.state.steps import STEPS, StateTools, StateWork


@dataclass(frozen=True, slots=True)
class StateResult:
    """What the analysis of a static state found.

    Attributes:
        event: its ``events.jsonl`` record (None: dismissed, no static state).
        dismissed_by: the step that dismissed it (None: analysed).
        pieces: its pieces as the last step left them (each with its object's id once
            tracked).
        states: its objects with their actions (the removed ones last).
        seconds: the time it took, by stage of the run's timing.
        step_seconds: the time each step took, by step name (``bench/bench_state.py``).
    """

    event: dict[str, object] | None
    dismissed_by: str | None
    pieces: Pieces
    states: tuple[ObjectState, ...] = ()
    seconds: dict[str, float] = field(default_factory=dict)
    step_seconds: dict[str, float] = field(default_factory=dict)


def check_steps(steps: Sequence[str]) -> None:
    """That the steps can run in this order: each after every step of an earlier phase
    (before recognition, recognition, the objects).

    Raises:
        ConfigError: a step out of its phase.
    """
    phases = [STEPS[name].phase for name in steps]
    for k in range(1, len(steps)):
        if phases[k] < phases[k - 1]:
            raise ConfigError(
                f"config state.steps: {steps[k]!r} cannot run after {steps[k - 1]!r} (it "
                "belongs before it); keep the order of `kitchenact config show`")


def analyse_state(snapshot: Frame, memory: StateMemory, tools: StateTools,
                  config: AnalysisConfig) -> StateResult:
    """Analyse one static state and move ``memory`` on to it (not when dismissed).

    Args:
        snapshot: the frame of the state.
        memory: what is kept of the states before (:class:`StateMemory`).
        tools: the session's segmenter, recogniser and calibration.
        config: every setting; ``config.state.steps`` the steps, in order.
    """
    work = StateWork(snapshot, memory, tools, config, Pieces(tools.segmenter.to_counter))
    seconds: dict[str, float] = defaultdict(float)
    steps: dict[str, float] = {}
    dismissed = _run(work, config.state.steps, seconds, steps)
    if dismissed is not None:
        return StateResult(None, dismissed, work.pieces, seconds=dict(seconds),
                           step_seconds=steps)
    event = {
        "frame": snapshot.index,
        "t": round(snapshot.t, 4),
        "objects": [state.to_json() for state in work.states],
    }
    return StateResult(event, None, work.pieces, tuple(work.states), dict(seconds), steps)


def recognise_pieces(snapshot: Frame, pieces: Pieces, memory: StateMemory, tools: StateTools,
                     config: AnalysisConfig) -> Pieces:
    """The recognition steps of ``config.state.steps`` (recognise, the splits and joins,
    the labels kept; not the dismissals) over given pieces of a snapshot: what recognition
    makes of them. A piece's :attr:`~Piece.object_id` marks a still object where it stood.
    """
    work = StateWork(snapshot, memory, tools, config, pieces)
    work.partial = {piece.object_id for piece in pieces
                    if piece.object_id is not None and piece.object_id in memory.partial}
    names = [name for name in config.state.steps
             if STEPS[name].phase == 1 and not STEPS[name].dismisses]
    _run(work, names, defaultdict(float))
    return work.pieces


def _run(work: StateWork, names: Sequence[str], seconds: dict[str, float],
         steps: dict[str, float] | None = None) -> str | None:
    """Run the steps; the name of the one that dismissed the state, if one did. The time
    of each goes to its stage in ``seconds`` and, by name, to ``steps``."""
    for name in names:
        step = STEPS[name]
        if work.arm_seen and not step.with_arm:
            continue
        clock = time.perf_counter()
        dismissed = step.run(work)
        took = time.perf_counter() - clock
        if step.timer is not None:
            seconds[step.timer] += took
        if steps is not None:
            steps[name] = took
        if dismissed:
            return name
    return None


def steps_page(config: AnalysisConfig | None = None) -> str:
    """docs/steps.md: the steps of a state in the order they run, what each is for and
    its settings (from the registry and the config's meanings).
    """
    config = config or AnalysisConfig()
    meanings = {name: (value, doc) for name, value, doc in describe(config)}
    lines = [
        "# The steps of a static state",
        "",
        "Generated by `kitchenact_cli.state.stage.steps_page()` from the registry",
        "(`kitchenact_cli/state/steps.py`); `tests/test_pipeline.py` checks it is current.",
        "On each new static state, `run` calls `state.stage.analyse_state`, which runs these",
        "steps in the order of `state.steps` in the config. A rule can be switched off by",
        "leaving it out of `state.steps` (" + ", ".join(f"`{n}`" for n in REQUIRED_STATE_STEPS)
        + " must stay);",
        "a step that dismisses the state ends it: a pause with the arm over the counter is",
        "no static state.",
        "",
    ]
    for number, name in enumerate(config.state.steps, 1):
        step = STEPS[name]
        lines += [f"## {number}. `{name}`", "", step.purpose, ""]
        if not step.with_arm:
            lines += ["Skipped when `arm_before_splits` saw an arm.", ""]
        for section in step.settings:
            if not section.startswith("state."):  # another stage's: `config show` has them
                lines.append(f"- the `{section}.*` settings")
                continue
            for key, (value, doc) in meanings.items():
                if key.startswith(section + "."):
                    lines.append(f"- `{key}` = `{value}`: {doc}")
        if step.settings:
            lines.append("")
    return "\n".join(lines).rstrip() + "\n"
