import json

import pytest

from gripforce.cli import main


def test_report_holds_every_table_and_plot_and_matches_the_json(tiny_run, learn_data, tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["evaluate", "--run", str(tiny_run), "--data", str(learn_data), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    report = json.loads((out / "report.json").read_text())
    assert set(report["splits"]) == {"held-out", "unseen", "unseen-single"}  # keyed by SplitKind
    held = report["splits"]["held-out"]
    assert held["trials"] == 40 and len(report["folds"]) == 2
    unseen = report["splits"]["unseen"]
    assert list(unseen["per_part"]) == ["gear_2"] and unseen["trials"] == 9
    assert unseen["label_noise_floor"] and unseen["against_truth"]  # simulated data: the truth is known
    md = (out / "report.md").read_text()
    html = (out / "report.html").read_text()
    for name in report["figures"]:
        assert (out / name).read_bytes()[:4] == b"\x89PNG"
    assert len(report["figures"]) == 7  # the training curves, a histogram and a scatter per split
    assert report["figures"][0] == "training-curves.png"
    assert html.count("data:image/png;base64,") == 7  # self-contained
    assert (
        "single model: the model of fold 0" in md
        and "`" not in html
        and "{}" not in html
        and "False" not in html
    )
    for text in (md, html):
        assert "Training results" in text and "Generalization" in text and "noise floor" in text
        assert report["info"]["data_fingerprint"][:16] in text
    # the numbers of the tables are those of the JSON
    a, p = held["accuracy_n"], held["precision_n"]
    assert f"{a:+.2f} ± {p:.2f}" in md and f"{a:+.2f} ± {p:.2f}" in html
    g = unseen["per_part"]["gear_2"]
    assert f"{g['accuracy_n']:+.2f} ± {g['precision_n']:.2f}" in md
    assert f"{held['accuracy_n']:+.2f} ± {held['precision_n']:.2f} N" in printed
    cov = unseen["coverage"]  # the predictor's interval, sized by the run's CV precision
    cv = json.loads((tiny_run / "cv.json").read_text())
    assert cov["cv_precision_n"] == cv["precision_n"] and set(cov["per_part"]) == {"gear_2", "all"}
    c = cov["per_part"]["gear_2"]
    assert c["trials"] == 9 and 0 <= c["below_safe"] <= c["below"] <= 1 - c["inside"]
    assert "Coverage of the interval" in md and f"{100 * c['inside']:.1f} %" in md


def test_predictions_csv_agrees_with_the_report(tiny_run, learn_data, tmp_path):
    """Every scored trial of every split is a row of predictions.csv; a split's A and P are the
    mean and standard deviation of its error_n column, as report.json has them."""
    import csv

    import numpy as np

    from gripforce.evaluation.predictions import COLUMNS

    out = tmp_path / "report"
    assert main(["evaluate", "--run", str(tiny_run), "--data", str(learn_data), "--out", str(out)]) == 0
    report = json.loads((out / "report.json").read_text())
    with (out / "predictions.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == COLUMNS
    for kind, entry in report["splits"].items():
        mine = [r for r in rows if r["split"] == kind]
        assert len(mine) == entry["trials"]
        err = np.array([float(r["error_n"]) for r in mine])
        assert err.mean() == pytest.approx(entry["accuracy_n"], abs=1e-3)
        assert err.std(ddof=1) == pytest.approx(entry["precision_n"], abs=1e-3)
        assert all(
            float(r["label_n"]) - float(r["prediction_n"]) == pytest.approx(float(r["error_n"]), abs=2e-4)
            for r in mine
        )
        assert {r["surface"] for r in mine} <= {"face", "lateral"} and all(
            float(r["grip_force_n"]) >= 20 for r in mine
        )
        at_cap = sum(float(r["label_n"]) >= 35.0 - 1e-3 for r in mine)  # labels are clipped at f_max_norm_n
        assert entry["labels_at_cap"] == at_cap == sum(p["labels_at_cap"] for p in entry["per_part"].values())
        if entry["coverage"]:  # the interval's share of labels inside it, as the report counts it
            inside = np.mean([int(r["inside_interval"]) for r in mine])
            assert inside == pytest.approx(entry["coverage"]["per_part"]["all"]["inside"])
        else:
            assert all(r["inside_interval"] == "" for r in mine)


def test_report_compare(tiny_run, learn_data, capsys):
    assert main(["evaluate", "--run", str(tiny_run), "--data", str(learn_data)]) == 0
    capsys.readouterr()
    assert (
        main(["report", "compare", str(tiny_run), str(tiny_run), "--out", str(tiny_run.parent / "cmp.md")])
        == 0
    )
    printed = capsys.readouterr().out
    assert "runs compared" in printed and "gear_2 A ± P" in printed and "noise floor RMSE" in printed
    md = (tiny_run.parent / "cmp.md").read_text()
    report = json.loads((tiny_run / "report" / "report.json").read_text())
    unseen = report["splits"]["unseen"]
    mine = (
        f"{unseen['accuracy_n']:+.2f} ± {unseen['precision_n']:.2f} | {unseen['rmse_n']:.2f} | "
        f"{unseen['label_noise_floor']['rmse_n']:.2f} |"
    )
    assert md.count(mine) == 2 and md.count("| baseline | a line in F_G |") == 1
    assert "configs differ" not in md  # one run twice: nothing differs
    assert main(["report", "compare", str(tiny_run), "--out", str(tiny_run.parent / "cmp.txt")]) == 1


def test_report_compare_names_the_config_fields_that_differ_and_renders_html(
    tiny_run, prior_run, learn_data, tmp_path, capsys
):
    from tests.browser import check_page

    for run in (tiny_run, prior_run):
        assert main(["evaluate", "--run", str(run), "--data", str(learn_data)]) == 0
    page = tmp_path / "cmp.html"
    assert main(["report", "compare", str(tiny_run), str(prior_run), "--out", str(page)]) == 0
    printed = capsys.readouterr().out
    assert "where the runs' configs differ" in printed and "prior" in printed
    text = page.read_text()
    assert "<td>configuration</td>" in text and "<td>none</td>" in text
    result = check_page(page)
    assert result["errors"] == []


def test_compare_needs_a_run_with_an_evaluation(tmp_path, capsys):
    (tmp_path / "run").mkdir()
    assert main(["report", "compare", str(tmp_path / "run")]) == 1
    assert "not a training run (no run.json)" in capsys.readouterr().err
    (tmp_path / "run" / "run.json").write_text(
        json.dumps({"config": {"model": "snn", "input_size": [64, 48]}})
    )
    assert main(["report", "compare", str(tmp_path / "run")]) == 1
    assert "no report yet; run 'gripforce evaluate --run" in capsys.readouterr().err


def test_bench_learn_draws_the_curve_beside_the_baselines(learn_data, tmp_path, capsys):
    config = tmp_path / "small.yaml"
    config.write_text(
        "model: snn\nmodel_args: {stem: 8, encoder: [16, 32, 64], decoder: [32, 16, 8, 8]}\n"
        "input_size: [64, 48]\nfolds: 2\nepochs: 1\nselection: last\n"
    )
    out = tmp_path / "learn"
    assert (
        main(
            [
                "bench",
                "learn",
                "--data",
                str(learn_data),
                "--config",
                str(config),
                "--train-trials",
                "40",
                "--train-trials",
                "20",
                "--out",
                str(out),
                "--json",
            ]
        )
        == 0
    )
    rows = json.loads(capsys.readouterr().out)
    assert [r["trials"] for r in rows] == [20, 40]  # sorted, each a run of its own
    for r in rows:
        assert set(r["baselines"]) == {"constant", "fg_line", "configuration"} and r["unseen_trials"] == 9
        assert r["noise_floor_rmse_n"] > 0 and r["rmse_n"] > 0
        run = json.loads((out / f"trials-{r['trials']}" / "run.json").read_text())
        assert sum(len(f) for f in run["fold_trials"]) == r["trials"]
    assert json.loads((out / "learning.json").read_text()) == rows
    assert (out / "learning.png").read_bytes()[:4] == b"\x89PNG"
    assert (
        main(
            [
                "bench",
                "learn",
                "--data",
                str(learn_data),
                "--config",
                str(config),
                "--train-trials",
                "1",
                "--out",
                str(out),
            ]
        )
        != 0
    )


def test_last_epochs_spread_reads_the_fold_history(tmp_path):
    from gripforce.evaluation.evaluate import last_epochs_spread
    from gripforce.runs import Run

    files = Run(tmp_path).fold(0)
    assert files.read_history() == [] and last_epochs_spread(files.read_history()) == {}
    files.folder.mkdir()
    files.history.write_text(
        json.dumps(
            [{"accuracy_n": a, "rmse_n": r} for a, r in ((5.0, 9.0), (0.5, 2.0), (-0.25, 1.5), (0.25, 1.75))]
        )
    )
    history = files.read_history()
    assert last_epochs_spread(history) == {
        "last_epochs": 3,
        "last_accuracy_range_n": 0.75,
        "last_rmse_range_n": 0.5,
    }
    assert last_epochs_spread(history, epochs=5) == {}


def test_the_cap_note_speaks_the_runs_unit():
    from gripforce.evaluation.render import cap_note

    assert "the force that maps to label 1" in cap_note("N") and "35 N by default" in cap_note("N")
    twist = cap_note("N m")
    assert "the torque that maps to label 1" in twist and "0.2 N m by default for a twist" in twist
    assert "35 N" not in twist
