"""The command line's refusals: what it says, and that it leaves nothing behind."""

from force_adapter_bench.cli import main


def test_a_report_without_finished_cells_is_refused_and_writes_nothing(tmp_path, capsys):
    output = tmp_path / "typo"
    assert main(["report", "demo", "--output", str(output)]) == 2
    error = capsys.readouterr().err
    assert f"no finished cells in {output.resolve() / 'results' / 'cells'}" in error and "--results" in error
    assert not output.exists()
