"""The command line's refusals: what it says, and that it leaves nothing behind."""

from force_adapter_bench.cli import main


def test_a_report_without_finished_cells_is_refused_and_writes_nothing(tmp_path, capsys):
    output = tmp_path / "typo"
    assert main(["report", "demo", "--output", str(output)]) == 2
    error = capsys.readouterr().err
    assert f"no finished cells in {output.resolve() / 'results' / 'cells'}" in error and "--results" in error
    assert not output.exists()


def test_a_preview_and_a_refused_run_leave_the_output_folder_unclaimed(tmp_path, capsys):
    """So that a previewed plan can still be edited: only a run (or a report) makes a folder the plan's."""
    output = tmp_path / "out"
    assert main(["stages", "demo", "--output", str(output)]) == 0
    assert "record/press_pump" in capsys.readouterr().out and not output.exists()
    assert main(["run", "demo", "--output", str(output), "--jobs", "0"]) == 2
    assert "--jobs must be >= 1, got 0" in capsys.readouterr().err and not output.exists()
