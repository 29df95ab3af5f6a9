"""`tlharl reproduce / plot / report`: argument handling, outputs, resume, refusals."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from tlharl import reproduce as reproduce_module
from tlharl.cli.reproduce import add_parser
from tlharl.errors import SpecError
from tlharl.experiments.results.read import read_results

SPEC = """
name = "grid-cli"
sessions = 3
episodes = 8
seed = 1
metric = "steps"
better = "lower"
comparisons = [["HAQL", "Q"]]

[quick]
sessions = 2
episodes = 6

[env]
id = "tlharl/GridWorld-v0"
options = { width = 4, height = 3 }

[[algorithms]]
name = "Q"
algo = "q"

[[algorithms]]
name = "HAQL"
algo = "haql"
provider = "model-value-iteration"
provider_options = { episodes = 30 }

[[claims]]
a = "HAQL"
b = "Q"
kind = "better_throughout_first"
paper_episode = 3
"""


def _run(*argv: str) -> int:
    parser = argparse.ArgumentParser(prog="tlharl")
    add_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(list(argv))
    return args.handler(args)


@pytest.fixture
def spec_file(tmp_path):
    path = tmp_path / "grid.toml"
    path.write_text(SPEC, encoding="utf-8")
    return path


def test_reproduce_writes_results_figures_and_report_then_resumes(spec_file, tmp_path, capsys):
    out = tmp_path / "out"
    assert (
        _run(
            "reproduce",
            str(spec_file),
            "--quick",
            "--out",
            str(out),
            "--backend",
            "serial",
            "--no-progress",
        )
        == 0
    )
    df = read_results(out / "grid-cli")
    assert (df["session"].nunique(), df["episode"].max()) == (2, 6)  # the quick scale
    assert (out / "report.md").is_file() and (out / "report.html").is_file()
    assert any((out / "figures").glob("grid-cli_curves.png"))
    assert "grid-cli: 4 units (4 computed, 0 resumed)" in capsys.readouterr().out

    assert (
        _run(
            "reproduce",
            str(spec_file),
            "--quick",
            "--out",
            str(out),
            "--backend",
            "serial",
            "--no-progress",
        )
        == 0
    )
    assert "(0 computed, 4 resumed)" in capsys.readouterr().out

    (out / "report.md").unlink()
    for path in (out / "figures").iterdir():
        path.unlink()
    assert _run("plot", str(out)) == 0 and any((out / "figures").glob("*.svg"))
    assert _run("report", str(out / "grid-cli"), "--window", "2") == 0
    assert (out / "grid-cli" / "report.md").is_file()


def test_reproduce_refuses_other_scale_in_the_same_folder(spec_file, tmp_path):
    out = tmp_path / "out"
    _run(
        "reproduce",
        str(spec_file),
        "--quick",
        "--out",
        str(out),
        "--backend",
        "serial",
        "--no-progress",
    )
    with pytest.raises(SpecError, match="holds results of a different spec \\(sessions"):
        _run(
            "reproduce",
            str(spec_file),
            "--sessions",
            "3",
            "--out",
            str(out),
            "--backend",
            "serial",
            "--no-progress",
        )


@pytest.mark.parametrize(
    "argv",
    [
        ["reproduce", "--sessions", "0"],
        ["reproduce", "--episodes", "-4"],
        ["reproduce", "--sessions", "many"],
        ["reproduce", "--backend", "threads"],
    ],
)
def test_bad_counts_and_backends_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as info:
        _run(*argv)
    assert info.value.code == 2
    assert "error:" in capsys.readouterr().err


def test_unknown_experiment_is_a_spec_error(tmp_path):
    with pytest.raises(SpecError, match=r"unknown experiment 'soccer'; accepted: .*soccer-kilobot"):
        _run("reproduce", "soccer", "--out", str(tmp_path / "o"))
    assert not (tmp_path / "o").exists()


def test_ctrl_c_keeps_finished_units_and_says_how_to_resume(
    spec_file, tmp_path, monkeypatch, capsys
):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    from tlharl.cli import main

    monkeypatch.setattr(reproduce_module, "run_experiment", interrupted)
    assert main(["reproduce", str(spec_file), "--out", str(tmp_path / "o"), "--no-progress"]) == 130
    assert capsys.readouterr().err.splitlines() == [
        "tlharl: interrupted: the finished units are kept; run the same command again to resume"
    ]


def _main_one_line(argv, capsys) -> str:
    from tlharl.cli import main

    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("tlharl: error:"), err
    return err[0]


def test_damaged_folders_give_one_line_errors(tmp_path, capsys):
    from tlharl.cli import main

    spec_file = tmp_path / "grid.toml"
    spec_file.write_text(SPEC, encoding="utf-8")
    out = tmp_path / "out"
    assert (
        main(
            ["reproduce", str(spec_file), "--out", str(out), "--backend", "serial", "--no-progress"]
        )
        == 0
    )
    capsys.readouterr()
    folder = out / "grid-cli"
    # an unfinished experiment beside a finished one does not block the report
    (out / "unfinished").mkdir()
    (out / "unfinished" / "spec.json").write_text((folder / "spec.json").read_text())
    assert main(["report", str(out)]) == 0
    capsys.readouterr()
    # a meta record that is not an object
    (folder / "meta.json").write_text("[1]")
    assert "meta record" in _main_one_line(["report", str(folder)], capsys)
    assert "meta record" in _main_one_line(
        ["reproduce", str(spec_file), "--out", str(out), "--backend", "serial", "--no-progress"],
        capsys,
    )


def _finished_grid_run(tmp_path, capsys) -> tuple[list[str], Path]:
    """The command line of a finished serial run of SPEC, and its output folder."""
    from tlharl.cli import main

    spec_file = tmp_path / "grid.toml"
    spec_file.write_text(SPEC, encoding="utf-8")
    out = tmp_path / "out"
    args = ["reproduce", str(spec_file), "--out", str(out), "--backend", "serial", "--no-progress"]
    assert main(args) == 0
    capsys.readouterr()
    return args, out


def test_resume_refuses_a_heuristic_made_with_another_provider_seed(tmp_path, capsys):
    import json

    args, out = _finished_grid_run(tmp_path, capsys)
    record = next((out / "grid-cli" / "heuristics").glob("*.json"))
    data = json.loads(record.read_text())
    data["seed"] = data["seed"] + 1  # as made by a tlharl that seeded providers differently
    record.write_text(json.dumps(data))
    assert "provider seed" in _main_one_line(args, capsys)


@pytest.mark.parametrize("damage", ["fifo", "no seed"])
def test_resume_refuses_a_heuristic_whose_provenance_cannot_be_read(tmp_path, capsys, damage):
    """A provenance record replaced by a FIFO, or stripped of its seed, is named as such
    (it read "made with provider seed None")."""
    import json
    import os

    args, out = _finished_grid_run(tmp_path, capsys)
    table = next((out / "grid-cli" / "heuristics").glob("*.npy"))
    record = table.with_suffix(".json")
    if damage == "fifo":
        record.unlink()
        os.mkfifo(record)
    else:
        data = json.loads(record.read_text())
        del data["seed"]
        record.write_text(json.dumps(data))
    line = _main_one_line(args, capsys)
    assert "no readable provenance record" in line and "None" not in line


def test_plot_of_results_off_the_spec_grid_draws_nothing(tmp_path, capsys):
    import pyarrow as pa
    import pyarrow.parquet as pq

    from tlharl.cli import main

    spec_file = tmp_path / "grid.toml"
    spec_file.write_text(SPEC, encoding="utf-8")
    out = tmp_path / "out"
    assert (
        main(
            ["reproduce", str(spec_file), "--out", str(out), "--backend", "serial", "--no-progress"]
        )
        == 0
    )
    capsys.readouterr()
    folder = out / "grid-cli"
    results = folder / "results.parquet"
    frame = pq.read_table(results).to_pandas()
    short = frame[~((frame["algorithm"] == "HAQL") & (frame["episode"] == 8))]
    pq.write_table(pa.Table.from_pandas(short, preserve_index=False), results)
    assert not (folder / "figures").exists()
    assert "rows of 'HAQL'" in _main_one_line(["plot", str(folder)], capsys)
    assert not (folder / "figures").exists()  # checked before anything was drawn


def test_the_report_lists_experiments_in_the_order_they_were_given(spec_file, tmp_path):
    """Two specs given as zz then aa: the report (and `tlharl report OUT`) keeps zz first,
    not the folders' sorted order."""
    second = tmp_path / "aa.toml"
    second.write_text(SPEC.replace('name = "grid-cli"', 'name = "aa-grid"'), encoding="utf-8")
    first = tmp_path / "zz.toml"
    first.write_text(SPEC.replace('name = "grid-cli"', 'name = "zz-grid"'), encoding="utf-8")
    out = tmp_path / "out"
    assert (
        _run(
            "reproduce",
            str(first),
            str(second),
            "--quick",
            "--out",
            str(out),
            "--backend",
            "serial",
            "--no-progress",
        )
        == 0
    )
    assert json.loads((out / "experiments.json").read_text())["experiments"] == [
        "zz-grid",
        "aa-grid",
    ]

    def order() -> tuple[int, int]:
        md = (out / "report.md").read_text(encoding="utf-8")
        return md.index("zz-grid"), md.index("aa-grid")

    zz, aa = order()
    assert zz < aa
    md = (out / "report.md").read_text(encoding="utf-8")  # HAQL's recorded h_decided is shown
    metrics = md.split("### Metrics", 1)[1].split("\n#", 1)[0]
    assert "share of steps where H overrode Q̂" in metrics
    haql = [line for line in metrics.splitlines() if line.startswith("| HAQL")]
    assert haql and "not recorded" not in haql[0] and "—" not in haql[0]
    (out / "report.md").unlink()
    assert _run("report", str(out)) == 0
    zz, aa = order()
    assert zz < aa
