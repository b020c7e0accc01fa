"""Building and running single stages of a plan's graph, for the tests of the bench's stages."""

from force_adapter_bench.stages import Stage, stage_graph
from force_adapter_bench.work import StageContext, run_stage


def graph(plan, layout, device="cpu") -> dict[str, Stage]:
    """The plan's stages by name, in the graph's order."""
    return {stage.name: stage for stage in stage_graph(plan, layout, device)}


def to_run(stages) -> list[str]:
    """The names of the stages with work, in order."""
    return [stage.name for stage in stages if stage.has_work]


def needs(stage: Stage) -> tuple[str, ...]:
    return tuple(map(str, stage.needs))


def do(plan, layout, runner, name: str, device: str = "cpu") -> None:
    """Run stage ``name``'s work as a run would, with ``runner`` standing in for its subprocesses."""
    run_stage(StageContext(plan, layout, runner), graph(plan, layout, device)[name])
