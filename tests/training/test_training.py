import copy
import json

import numpy as np
import pytest
import torch

from gripforce.cli import main
from gripforce.data import Dataset
from gripforce.errors import ConfigError, GripforceError
from gripforce.models import create_model
from gripforce.runs import Run
from gripforce.runs.checkpoint import load_checkpoint
from gripforce.training.config import TrainConfig
from gripforce.training.run import train_run
from gripforce.training.sam import make_optimizer, training_step

SMALL_SNN = {"stem": 16, "encoder": [32, 64, 128], "decoder": [64, 32, 16, 16]}


def test_sam_leaves_batch_norm_statistics_to_the_first_pass():
    torch.manual_seed(0)
    model = create_model("snn", input_size=(64, 48), **SMALL_SNN)
    x, y = torch.randn(4, 2, 3, 48, 64), torch.rand(4)
    reference = copy.deepcopy(model)
    reference.train()
    reference(x)  # one forward: what the running statistics should become
    opt = make_optimizer(model, 0.1, 0.9, 0.0, True, 0.05)
    training_step(model, opt, lambda: torch.nn.functional.mse_loss(model(x), y))
    ref_bn = [m for m in reference.modules() if isinstance(m, torch.nn.BatchNorm2d)]
    got_bn = [m for m in model.modules() if isinstance(m, torch.nn.BatchNorm2d)]
    for r, g in zip(ref_bn, got_bn):
        assert torch.allclose(r.running_mean, g.running_mean, atol=1e-6)
        assert torch.allclose(r.running_var, g.running_var, atol=1e-5)
        assert g.momentum == r.momentum  # restored after the second pass


def test_training_beats_the_constant_predictor(learn_data, tmp_path):
    cfg = TrainConfig(model="snn", model_args=SMALL_SNN, input_size=(64, 48), folds=3, epochs=10, seed=0)
    result = train_run(learn_data, cfg, tmp_path / "run", only_folds=[0])
    const = result.baselines["constant"]["rmse_n"]
    print(f"held-out RMSE {result.rmse_n:.2f} N against the constant predictor's {const:.2f} N")
    assert result.rmse_n < 0.75 * const
    run = json.loads((tmp_path / "run" / "run.json").read_text())
    with Dataset.open(learn_data) as ds:
        validation = set(ds.split_ids("validation"))
    assert not validation & {i for fold in run["fold_trials"] for i in fold}  # unseen parts stay unseen


def test_checkpoint_rebuilds_the_model_alone(learn_data, tmp_path):
    cfg = TrainConfig(model="resnet18", theta=True, input_size=(64, 48), folds=2, epochs=1, max_trials=40)
    train_run(learn_data, cfg, tmp_path / "run", only_folds=[1])
    model, info = load_checkpoint(tmp_path / "run" / "fold-1" / "model.pt")
    assert info["arch"] == "resnet18" and info["theta"] is True and info["fold"] == 1
    assert info["preprocess"]["input_size"] == [64, 48] and len(info["preprocess"]["mean"]) == 3
    assert info["labels"]["f_max_norm_n"] == 35.0 and len(info["data_fingerprint"]) == 64
    x = torch.randn(2, 2, 3, 48, 64)
    theta = torch.tensor([0.0, 30.0])
    again, _ = load_checkpoint(tmp_path / "run" / "fold-1" / "model.pt")
    assert torch.equal(model(x, theta), again(x, theta))


def test_training_resumes_after_a_crash(learn_data, tmp_path):
    cfg = TrainConfig(
        model="snn", model_args=SMALL_SNN, input_size=(64, 48), folds=2, epochs=3, max_trials=40
    )

    def crash(report):
        if report.epoch == 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        train_run(learn_data, cfg, tmp_path / "run", only_folds=[0], on_epoch=crash)
    history = json.loads((tmp_path / "run" / "fold-0" / "history.json").read_text())
    assert [h["epoch"] for h in history] == [0, 1]
    seen = []
    train_run(learn_data, cfg, tmp_path / "run", only_folds=[0], on_epoch=lambda r: seen.append(r.epoch))
    assert seen == [2]  # only the epoch that had not run
    final = json.loads((tmp_path / "run" / "fold-0" / "history.json").read_text())
    assert [h["epoch"] for h in final] == [0, 1, 2] and final[:2] == history
    other = cfg.model_copy(update={"lr": 0.01})
    with pytest.raises(GripforceError, match="another config"):
        train_run(learn_data, other, tmp_path / "run", only_folds=[0])


def test_train_cli(learn_data, tmp_path, capsys):
    config = tmp_path / "train.yaml"
    config.write_text(
        "model_args: {stem: 16, encoder: [32, 64, 128], decoder: [64, 32, 16, 16]}\nmax_trials: 30\n"
    )
    code = main(
        [
            "train",
            "--data",
            str(learn_data),
            "--model",
            "snn",
            "--folds",
            "2",
            "--epochs",
            "1",
            "--input-size",
            "64x48",
            "--bf16",
            "--lr",
            "0.05",
            "--batch-size",
            "8",
            "--seed",
            "3",
            "--config",
            str(config),
            "--out",
            str(tmp_path / "run"),
        ]
    )
    out = capsys.readouterr()
    assert code == 0, out.err
    assert "cross-validated over 30 training trials (2 folds)" in out.out
    assert (tmp_path / "run" / "fold-0" / "model.pt").is_file() and (tmp_path / "run" / "cv.json").is_file()
    recorded = json.loads((tmp_path / "run" / "run.json").read_text())["config"]
    assert recorded["bf16"] is True and (recorded["lr"], recorded["batch_size"], recorded["seed"]) == (
        0.05,
        8,
        3,
    )
    code = main(["train", "--data", str(learn_data), "--folds", "1", "--out", str(tmp_path / "bad")])
    assert code == 1 and "folds = 1: must be within 2..50" in capsys.readouterr().err


def test_bench_train_prints_both_paths(capsys):
    assert (
        main(
            [
                "bench",
                "train",
                "--input-size",
                "64x48",
                "--steps",
                "1",
                "--batch",
                "4",
                "--model",
                "resnet18",
                "--json",
            ]
        )
        == 0
    )
    (row,) = json.loads(capsys.readouterr().out)
    assert row["model"] == "resnet18" and row["batch"] == 4
    # the loader path trains on every sample of the bench's dataset (4 x 1 steps), the in-memory
    # one on as many batches; a rate is the samples over the seconds they took
    assert row["loader_samples"] == 4 and row["in_memory_samples"] == 4
    assert row["loader_samples_per_s"] == pytest.approx(row["loader_samples"] / row["loader_s"])
    assert row["in_memory_samples_per_s"] == pytest.approx(row["in_memory_samples"] / row["in_memory_s"])
    assert row["loader_share"] == pytest.approx(row["loader_samples_per_s"] / row["in_memory_samples_per_s"])


@pytest.mark.slow
def test_two_processes_through_torchrun(learn_data, tmp_path):
    """The CLI under torchrun, end to end (the DDP arithmetic itself: tests/training/test_ddp.py,
    default run)."""
    import os
    import subprocess
    import sys

    config = tmp_path / "train.yaml"
    config.write_text(
        "model_args: {stem: 16, encoder: [32, 64, 128], decoder: [64, 32, 16, 16]}\nmax_trials: 32\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path), "OMP_NUM_THREADS": "1"}
    from tests.training.test_ddp import _free_port

    cmd = [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--nproc_per_node",
        "2",
        "--master_port",
        str(_free_port()),
        "-m",
        "gripforce.cli",
        "train",
        "--data",
        str(learn_data),
        "--folds",
        "2",
        "--fold",
        "0",
        "--epochs",
        "1",
        "--input-size",
        "64x48",
        "--device",
        "cpu",
        "--config",
        str(config),
        "--out",
        str(tmp_path / "run"),
    ]
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert (tmp_path / "run" / "fold-0" / "model.pt").is_file()


def test_the_kept_epoch_is_chosen_without_the_held_out_fold(learn_data, tmp_path):
    """The inner validation split that picks the epoch is carved from the fold's training trials;
    no held-out trial is in it, and the kept checkpoint is its minimum (or the last epoch)."""
    from gripforce.runs.checkpoint import load_checkpoint

    cfg = TrainConfig(
        model="snn", model_args=SMALL_SNN, input_size=(64, 48), folds=2, epochs=3, max_trials=40, seed=1
    )
    train_run(learn_data, cfg, tmp_path / "inner", only_folds=[0])
    run = json.loads((tmp_path / "inner" / "run.json").read_text())
    fold = json.loads((tmp_path / "inner" / "fold-0" / "fold.json").read_text())
    held, training = set(run["fold_trials"][0]), set(run["fold_trials"][1])
    select = set(fold["select_trials"])
    assert fold["selection"] == "inner" and len(select) == round(0.15 * len(training))
    assert select <= training and not select & held
    history = json.loads((tmp_path / "inner" / "fold-0" / "history.json").read_text())
    kept = min(history, key=lambda r: r["select_mse"])
    assert load_checkpoint(tmp_path / "inner" / "fold-0" / "model.pt")[1]["metrics"]["epoch"] == kept["epoch"]
    assert fold["train_trials"] == len(training) - len(select)  # the selection trials are not fitted on

    last = cfg.model_copy(update={"selection": "last"})
    train_run(learn_data, last, tmp_path / "last", only_folds=[0])
    info = load_checkpoint(tmp_path / "last" / "fold-0" / "model.pt")[1]
    assert info["metrics"]["epoch"] == 2


def test_a_model_given_the_grip_force_uses_it_and_starts_as_the_line(learn_data, tmp_path):
    """prior fg_line: the untrained model is close to the F_G line fitted on its training trials
    (exactly that line with no correction); after training its prediction still moves with F_G
    on one fixed image pair."""
    from gripforce.baselines import fit_predict
    from gripforce.data.cache import build_cache
    from gripforce.models import create_model
    from gripforce.runs.checkpoint import load_checkpoint

    cfg = TrainConfig(
        model="snn",
        model_args=SMALL_SNN,
        input_size=(64, 48),
        folds=2,
        epochs=1,
        max_trials=40,
        prior="fg_line",
        grip_force=True,
        selection="last",
        optimizer="adamw",
        lr=1e-3,
    )
    fresh = create_model("snn", **cfg.arch_args()).eval()
    pair, theta = torch.zeros(3, 2, 3, 48, 64), torch.zeros(3)
    force = torch.tensor([20.0, 40.0, 60.0])
    fresh.interpreter.prior.copy_(torch.tensor([0.1, 0.6]))
    line = [0.1 + 0.6 * f / 60 for f in (20, 40, 60)]
    with torch.no_grad():
        assert fresh(pair, theta, force).numpy() == pytest.approx(
            line, abs=0.01
        )  # the head starts tenfold small
        fresh.interpreter.mlp[-1].weight.zero_()
        assert fresh(pair, theta, force).numpy() == pytest.approx(
            line, abs=1e-6
        )  # no correction: exactly the line
    with pytest.raises(ValueError, match="takes grip_force_n"):
        fresh(pair, theta)
    train_run(learn_data, cfg, tmp_path / "fg", only_folds=[0])
    model, info = load_checkpoint(tmp_path / "fg" / "fold-0" / "model.pt")
    assert info["grip_force"] is True
    run = json.loads((tmp_path / "fg" / "run.json").read_text())
    with Dataset.open(learn_data) as ds:
        cache = build_cache(ds, (64, 48))
    row_of = {int(t): r for r, t in enumerate(cache.ids)}
    fit = np.array([row_of[t] for t in run["fold_trials"][1]])
    fit = np.sort(fit)
    line = fit_predict("fg_line", cache.features(fit), cache.labels[fit], cache.features(fit[:1]))
    coef = model.interpreter.prior.numpy()
    assert coef[0] + coef[1] * cache.grip_force_n[fit[0]] / 60 == pytest.approx(line[0], abs=1e-5)
    x = (
        torch.from_numpy(np.array(cache.pairs[fit[:1]])).float().permute(0, 1, 4, 2, 3).repeat(3, 1, 1, 1, 1)
        / 255
    )
    with torch.no_grad():
        out = model.eval()(x, torch.zeros(3), force).numpy()
    assert out[0] < out[1] < out[2]  # the same images, more grip force: more permitted force


def test_a_model_correcting_the_configuration_regressor_starts_as_it_and_needs_the_surface(
    learn_data, tmp_path
):
    """prior configuration: with no correction the model is exactly the configuration-only
    regressor fitted on its training trials (F_G, surface, theta), so its output moves with
    the surface on one fixed image pair; the trained checkpoint says it takes all three."""
    from gripforce.baselines import GripFeatures, fit_coefficients, fit_predict
    from gripforce.data.cache import build_cache
    from gripforce.models import create_model

    cfg = TrainConfig(
        model="snn",
        model_args=SMALL_SNN,
        input_size=(64, 48),
        folds=2,
        epochs=1,
        max_trials=40,
        prior="configuration",
        selection="last",
        optimizer="adamw",
        lr=1e-3,
    )
    assert cfg.inputs == {"theta": True, "grip_force": True, "surface": True}
    with Dataset.open(learn_data) as ds:
        cache = build_cache(ds, (64, 48))
    rows = np.arange(len(cache.ids))
    rng = np.random.default_rng(0)
    # a known configuration regressor, one that favours lateral grips and falls with theta
    feats = GripFeatures(rng.uniform(20, 60, 200), rng.random(200) < 0.5, rng.uniform(-30, 30, 200))
    y = 0.2 + 0.5 * feats.grip_force_n / 60 + 0.15 * feats.lateral - 0.1 * np.abs(feats.theta_deg) / 90
    fresh = create_model("snn", **cfg.arch_args()).eval()
    fresh.interpreter.prior.copy_(
        torch.as_tensor(fit_coefficients("configuration", feats, y), dtype=torch.float32)
    )
    with torch.no_grad():
        fresh.interpreter.mlp[-1].weight.zero_()
        test = GripFeatures(
            np.array([30.0, 30.0, 50.0]), np.array([False, True, True]), np.array([0.0, 0.0, 20.0])
        )
        pair = (
            torch.from_numpy(np.array(cache.pairs[rows[:1]]))
            .float()
            .permute(0, 1, 4, 2, 3)
            .repeat(3, 1, 1, 1, 1)
            / 255
        )
        out = fresh(
            pair,
            torch.tensor(test.theta_deg, dtype=torch.float32),
            torch.tensor(test.grip_force_n, dtype=torch.float32),
            torch.tensor(test.lateral, dtype=torch.float32),
        ).numpy()
    assert out == pytest.approx(fit_predict("configuration", feats, y, test), abs=1e-5)
    assert out[1] - out[0] == pytest.approx(0.15, abs=1e-4)  # the same images, another surface
    with pytest.raises(ValueError, match="takes lateral"):
        fresh(pair, torch.zeros(3), torch.full((3,), 40.0))
    train_run(learn_data, cfg, tmp_path / "cfg", only_folds=[0])
    from gripforce.runs.checkpoint import load_checkpoint

    _, info = load_checkpoint(tmp_path / "cfg" / "fold-0" / "model.pt")
    assert (info["theta"], info["grip_force"], info["surface"]) == (True, True, True)


def test_warm_up_rises_linearly_then_follows_the_schedule():
    from gripforce.training.trainer import lr_factor

    cfg = TrainConfig(epochs=10, warmup_epochs=2, lr_schedule="cosine")
    assert lr_factor(0.0, cfg) == pytest.approx(0.01 * 1.0)
    assert lr_factor(1.0, cfg) == pytest.approx((0.01 + 0.99 * 0.5) * 0.5 * (1 + np.cos(np.pi * 0.1)))
    assert lr_factor(5.0, cfg) == pytest.approx(0.5)  # warm-up over, cosine half way
    assert lr_factor(10.0, cfg) == pytest.approx(0.0, abs=1e-12)
    flat = TrainConfig(epochs=10)
    assert {lr_factor(e, flat) for e in (0.0, 3.5, 10.0)} == {1.0}


def test_clipping_bounds_the_step_a_huge_gradient_takes():
    torch.manual_seed(0)
    model = torch.nn.Linear(3, 1)
    x, y = torch.randn(8, 3), torch.full((8,), 1e4)
    before = torch.cat([p.detach().flatten() for p in model.parameters()])
    opt = make_optimizer(model, 1.0, 0.0, 0.0, False, 0.05)
    training_step(model, opt, lambda: torch.nn.functional.mse_loss(model(x).squeeze(1), y), clip_norm=0.5)
    after = torch.cat([p.detach().flatten() for p in model.parameters()])
    assert torch.linalg.vector_norm(after - before) == pytest.approx(
        0.5, rel=1e-4
    )  # plain SGD: lr x the clipped norm


def test_the_weight_average_is_what_is_kept(learn_data, tmp_path):
    cfg = TrainConfig(
        model="snn",
        model_args=SMALL_SNN,
        input_size=(64, 48),
        folds=2,
        epochs=2,
        max_trials=40,
        ema_decay=0.9,
        warmup_epochs=1,
        grad_clip_norm=1.0,
        selection="last",
    )
    train_run(learn_data, cfg, tmp_path / "run", only_folds=[0])
    kept, _ = load_checkpoint(tmp_path / "run" / "fold-0" / "model.pt")
    # the fold's last training state holds the raw weights; the kept model is their average, not them
    from gripforce.training.run import plan_run
    from gripforce.training.trainer import FoldTrainer

    with Dataset.open(learn_data) as ds:
        plan = plan_run(ds, cfg)
        labels = ds.meta.labels
    fit, _ = plan.selection_split(0, cfg)
    trainer = FoldTrainer(plan.cache, fit, plan.split(0)[1], cfg, plan.spec, labels, 0, torch.device("cpu"))
    assert trainer.schedule.get_last_lr()[0] == pytest.approx(0.01 * cfg.lr)  # the warm-up's first step
    for e in range(cfg.epochs):
        trainer.train_epoch(e)
    raw = trainer.model.state_dict()
    avg = trainer.scored_model.state_dict()
    name = next(k for k in raw if k.endswith("weight") and raw[k].ndim > 1)
    assert not torch.allclose(raw[name], avg[name])
    assert torch.allclose(
        kept.state_dict()[name], avg[name]
    )  # same seed, same steps: the run kept the average


def test_fine_tuning_starts_from_a_run_and_refuses_another_architecture(
    tiny_run, learn_data, tmp_path, capsys
):
    from gripforce.runs import Run

    tiny = {"stem": 8, "encoder": [16, 32, 64], "decoder": [32, 16, 8, 8]}
    cfg = TrainConfig(
        model="snn",
        model_args=tiny,
        input_size=(64, 48),
        folds=2,
        epochs=1,
        max_trials=40,
        selection="last",
        init_run=str(tiny_run),
        freeze_encoder=True,
        optimizer="adamw",
        lr=1e-3,
    )
    train_run(learn_data, cfg, tmp_path / "ft", only_folds=[1])
    start, _ = load_checkpoint(tiny_run / "fold-1" / "model.pt")
    tuned, info = load_checkpoint(tmp_path / "ft" / "fold-1" / "model.pt")
    assert info["train_config"]["init_run"] == str(tiny_run)  # the new run records where it started
    assert Run.open(tmp_path / "ft").record.config["init_run"] == str(tiny_run)
    for (name, a), b in zip(start.state_dict().items(), tuned.state_dict().values()):
        if name.startswith("interpreter.mlp") and a.dtype.is_floating_point:
            continue
        if ("running_" in name) or name.endswith("num_batches_tracked"):
            continue  # batch-norm statistics follow the new images
        assert torch.equal(a, b), f"{name} moved although the encoder is frozen"
    assert not all(
        torch.equal(a, b) for a, b in zip(start.interpreter.parameters(), tuned.interpreter.parameters())
    )
    train_run(learn_data, cfg, tmp_path / "ft", only_folds=[1])  # resumed: the finished fold stands
    again, _ = load_checkpoint(tmp_path / "ft" / "fold-1" / "model.pt")
    assert all(torch.equal(a, b) for a, b in zip(tuned.state_dict().values(), again.state_dict().values()))
    for bad, why in (
        (
            cfg.model_copy(update={"model": "resnet18", "model_args": {}}),
            "a snn run; this config trains resnet18",
        ),
        (cfg.model_copy(update={"input_size": (96, 72)}), r"input_size \[64, 48\] there, \[96, 72\] here"),
        (cfg.model_copy(update={"prior": "fg_line"}), "prior 'none' there, 'fg_line' here"),
    ):
        with pytest.raises(ConfigError, match=why):
            train_run(learn_data, bad, tmp_path / "bad", only_folds=[0])
    with pytest.raises(ConfigError, match="freeze_encoder: needs init_run"):
        train_run(learn_data, cfg.model_copy(update={"init_run": None}), tmp_path / "bad2", only_folds=[0])
    capsys.readouterr()
    assert (
        main(
            [
                "train",
                "--data",
                str(learn_data),
                "--init",
                str(tmp_path / "nowhere"),
                "--out",
                str(tmp_path / "y"),
            ]
        )
        == 1
    )
    assert "not a training run" in capsys.readouterr().err


def test_train_writes_history_csv_and_tensorboard_curves(learn_data, tmp_path, capsys):
    """Each fold's epochs land in history.csv and, with --tensorboard, in event files that
    TensorBoard's own reader reads back."""
    import csv

    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    out = tmp_path / "run"
    code = main(
        [
            "train",
            "--data",
            str(learn_data),
            "--model",
            "snn_narrow",
            "--folds",
            "2",
            "--epochs",
            "2",
            "--input-size",
            "64x48",
            "--max-trials",
            "30",
            "--out",
            str(out),
            "--tensorboard",
        ]
    )
    assert code == 0, capsys.readouterr().err
    for k in (0, 1):
        with (out / f"fold-{k}" / "history.csv").open() as f:
            rows = list(csv.DictReader(f))
        assert [int(r["epoch"]) for r in rows] == [0, 1]
        assert {"train_loss", "rmse_n", "select_rmse_n", "lr"} <= set(rows[0])
        events = EventAccumulator(str(out / "tensorboard" / f"fold-{k}"))
        events.Reload()
        rmse = events.Scalars("rmse_n/held_out")
        assert [e.step for e in rmse] == [1, 2]
        assert rmse[-1].value == pytest.approx(float(rows[-1]["rmse_n"]), rel=1e-5)


def test_training_takes_the_z_pulls_of_a_dataset_with_other_directions_and_says_so(tmp_path, capsys):
    from tests.conftest import record_campaign

    data = record_campaign(
        tmp_path,
        """
name: dirs
rig: {kind: simulated, seed: 1, image_size: [64, 48]}
grip: {forces_n: [20, 40, 60]}
pull: {directions: [z, y]}
parts:
  - name: gear
    surfaces: [face]
    poses: {face: {y_mm: [-4, 4], z_mm: [30, 30], theta_deg: [0, 0], y_step_mm: 2}}
""",
    )
    from gripforce.data.cache import build_cache

    with Dataset.open(data) as ds:
        z_ok = [r.id for r in ds.trials(status="ok", pull="z")]
        assert len(ds.trials(pull="y")) == 15 and len(z_ok) > 0
        assert build_cache(ds, (32, 24)).ids.tolist() == z_ok
    args = ["--model", "snn", "--folds", "2", "--epochs", "1", "--input-size", "32x24", "--fold-by", "trial"]
    code = main(["train", "--data", str(data), *args, "--out", str(tmp_path / "run")])
    out = capsys.readouterr()
    assert code == 0, out.err
    assert "15 of its 30 trials pull along other directions than z" in out.err
    assert f"cross-validated over {len(z_ok)} training trials" in out.out
    with Dataset.open(data) as ds:
        y_ok = [r.id for r in ds.trials(status="ok", pull="y")]
        assert build_cache(ds, (32, 24), pull="y").ids.tolist() == y_ok  # beside the z cache: both kept
        assert build_cache(ds, (32, 24)).ids.tolist() == z_ok
    code = main(["train", "--data", str(data), *args, "--pull", "y", "--out", str(tmp_path / "run-y")])
    out = capsys.readouterr()
    assert code == 0, out.err
    assert "15 of its 30 trials pull along other directions than y" in out.err
    assert f"cross-validated over {len(y_ok)} training trials" in out.out
    assert Run.open(tmp_path / "run-y").record.pull == "y" and Run.open(tmp_path / "run").record.pull == "z"
    with Dataset.open(data) as ds:  # predict says which direction its force is along
        folder = ds.trial_dir(y_ok[0])
    frames = [str(folder / "left.png"), str(folder / "right.png")]
    assert main(["predict", *frames, "--run", str(tmp_path / "run-y"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["prediction"]["pull"] == "y"
    assert main(["predict", *frames, "--run", str(tmp_path / "run-y")]) == 0
    assert "safe force along y (the run's pull direction)" in capsys.readouterr().out
    code = main(["train", "--data", str(data), *args, "--pull", "30", "--out", str(tmp_path / "run-30")])
    assert code == 1 and "no labelled trials along 30 in split 'train'" in capsys.readouterr().err


def _twisting_campaign(name: str, directions: str) -> str:
    """A small simulated campaign pulling along ``directions`` on a wrist fine enough to twist
    (54 trials with three directions: gear's face for training, gear_2's lateral for validation)."""
    return f"""
name: {name}
rig: {{kind: simulated, seed: 1, image_size: [64, 48], sim: {{pull: {{torque_noise_nm: 0.005}}}}}}
grip: {{forces_n: [20, 40, 60]}}
pull: {{directions: {directions}}}
parts:
  - name: gear
    surfaces: [face]
    poses: {{face: {{y_mm: [-4, 4], z_mm: [30, 30], theta_deg: [0, 0], y_step_mm: 2}}}}
  - name: gear_2
    surfaces: [lateral]
    poses: {{lateral: {{y_mm: [0, 0], z_mm: [0, 0], theta_deg: [0, 0]}}}}
"""


def test_a_run_on_the_twist_learns_its_torque_in_n_m_and_decides_in_n_m(tmp_path, capsys):
    from tests.conftest import record_campaign

    data = record_campaign(tmp_path, _twisting_campaign("twists", "[z, twist]"))
    args = ["--model", "snn", "--folds", "2", "--epochs", "1", "--input-size", "32x24", "--fold-by", "trial"]
    code = main(["train", "--data", str(data), *args, "--pull", "twist", "--out", str(tmp_path / "run")])
    out = capsys.readouterr()
    assert code == 0, out.err
    assert "N m, RMSE " in out.out and "a line in F_G" in out.out
    record = Run.open(tmp_path / "run").record
    assert record.pull == "twist" and record.labels["f_max_norm_n"] == 0.2  # the twist's rule, N m
    assert main(["evaluate", "--run", str(tmp_path / "run"), "--data", str(data)]) == 0
    shown = capsys.readouterr().out
    assert "label noise floor ± 0.00" in shown and " N m against the training mean " in shown
    report = json.loads((tmp_path / "run" / "report" / "report.json").read_text())
    assert report["unit"] == "N m"
    floor = report["splits"]["held-out"]["label_noise_floor"]["rmse_n"]
    assert floor < 0.015  # the label's noise against the simulated truth, N m: within the twist's epsilon
    with Dataset.open(data) as ds:
        folder = ds.trial_dir(ds.trials(pull="twist", status="ok")[0].id)
    frames = [str(folder / "left.png"), str(folder / "right.png")]
    assert main(["predict", *frames, "--run", str(tmp_path / "run"), "--required-force", "5"]) == 0
    said = capsys.readouterr().out
    assert "safe torque about the closing axis" in said and "0.01 N m margin" in said
    assert "REGRIP" in said and "< 5 N m" in said  # 5 N m is far beyond any twist here
    assert main(["predict", *frames, "--run", str(tmp_path / "run"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["unit"] == "N m"


def test_an_interpreter_of_several_outputs_answers_each_alone_as_the_column_of_the_whole():
    from gripforce.models.layers import Interpreter

    torch.manual_seed(0)
    whole = Interpreter(12, (8, 8), 0.0, grip_force=True, prior="fg_line", outputs=3).eval()
    whole.prior.copy_(torch.tensor([[0.2, 0.01], [0.5, 0.0], [0.1, 0.02]]))  # (K, k): a line per output
    x, force = torch.randn(5, 12), torch.tensor([20.0, 30.0, 40.0, 50.0, 60.0])
    every = whole(x, grip_force_n=force)
    assert every.shape == (5, 3)
    for k in range(3):
        alone = Interpreter(12, (8, 8), 0.0, grip_force=True, prior="fg_line", outputs=3, output=k).eval()
        alone.load_state_dict(whole.state_dict())
        assert alone(x, grip_force_n=force).shape == (5,)
        assert torch.equal(alone(x, grip_force_n=force), every[:, k])
    one = Interpreter(12, (8, 8), 0.0, grip_force=True, prior="fg_line")  # as every run before several
    assert one.prior.shape == (2,) and one(x, grip_force_n=force).shape == (5,)
    assert "mlp.0.weight" in one.state_dict() and "mlp.2.5.weight" in whole.state_dict()  # a tower each
    with pytest.raises(ValueError, match="output 3 of 3 outputs"):
        Interpreter(12, (8,), outputs=3, output=3)


def test_the_loss_and_the_prior_of_several_pulls_are_each_rows_own():
    from gripforce.data.cache import PairCache
    from gripforce.training.trainer import own_output, prior_coefficients

    p = torch.tensor([[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]])
    assert own_output(p, torch.tensor([2, 0])).tolist() == pytest.approx([0.3, 0.4])
    assert own_output(p[:, 0], torch.tensor([1, 1])) is not None  # one output: itself
    n = 40
    force = np.tile(np.linspace(20, 60, n // 2), 2).astype(np.float32)
    heads = np.repeat([0, 1], n // 2)
    labels = np.where(heads == 0, 0.01 * force, 0.5 - 0.005 * force).astype(np.float32)  # a line each
    cache = PairCache(
        pairs=np.zeros((n, 2, 2, 2, 3), np.uint8),
        ids=np.arange(n),
        labels=labels,
        theta=np.zeros(n, np.float32),
        grip_force_n=force,
        lateral=np.zeros(n, bool),
        parts=["a"] * n,
        splits=[["train"]] * n,
        true_labels=np.full(n, np.nan, np.float32),
        fingerprint="x",
        size=(2, 2),
        heads=heads,
    )
    coef = prior_coefficients("fg_line", cache, np.arange(n), outputs=2)
    assert coef.shape == (2, 2)
    assert coef[0].tolist() == pytest.approx([0.0, 0.6], abs=1e-5)  # F_G / 60; each on its own rows alone
    assert coef[1].tolist() == pytest.approx([0.5, -0.3], abs=1e-5)


def test_a_config_of_several_pulls_is_checked_where_it_is_read():
    cfg = TrainConfig(pull=["z", "y", "twist"])
    assert cfg.pull == "z,y,twist" and cfg.pulls == ("z", "y", "twist") and cfg.unit == "label units"
    assert cfg.arch_args()["outputs"] == 3
    assert "outputs" not in TrainConfig(pull="z").arch_args()  # a z run's model is built as before
    for bad, rule in (
        ({"pull": "z,y,z"}, "z named twice"),
        ({"pull": "z,sideways"}, "pull direction 'sideways'"),
        ({"pull": "z,y", "target": "lever"}, "learns capacities"),
        ({"pull": "z,y", "model_args": {"outputs": 2}}, "set by pull z,y"),
        ({"pull": "y", "model_args": {"outputs": 2}}, "name it \\(output\\)"),
    ):
        with pytest.raises(ValueError, match=rule):
            TrainConfig(**bad)


def test_one_model_learns_every_pulls_capacity_and_serves_each_as_a_run_of_its_own(tmp_path, capsys):
    from tests.conftest import record_campaign

    data = record_campaign(tmp_path, _twisting_campaign("wrench", "[z, y, twist]"))
    args = ["--model", "snn", "--folds", "2", "--epochs", "1", "--input-size", "32x24", "--fold-by", "trial"]
    args += ["--grip-force", "--prior", "fg_line"]
    run = tmp_path / "run"
    code = main(["train", "--data", str(data), *args, "--pull", "z,y,twist", "--out", str(run)])
    out = capsys.readouterr()
    assert code == 0, out.err
    assert "label units" in out.err  # the shared epochs, each label on its own pull's scale
    with Dataset.open(data) as ds:
        along = {
            p: [r.id for r in ds.trials(status="ok", split="train", pull=p)] for p in ("z", "y", "twist")
        }
    for pull, unit in (("z", "N"), ("y", "N"), ("twist", "N m")):
        (line,) = [ln for ln in out.out.splitlines() if f"snn (its {pull} output)" in ln]
        assert f"cross-validated over {len(along[pull])} training trials" in line
        assert f" {unit}, RMSE " in line and line.endswith(f"-> {run / 'heads' / pull}")
    shared = Run.open(run)
    assert shared.record.pulls == ("z", "y", "twist")
    with pytest.raises(GripforceError, match="a run of several pulls.*RUN/heads/y"):
        _ = shared.record.pull
    whole, _ = load_checkpoint(shared.fold(0).checkpoint)
    with Dataset.open(data) as ds:
        folder = ds.trial_dir(along["y"][0])
    for k, pull in enumerate(("z", "y", "twist")):
        head = Run.open(run / "heads" / pull)
        rec = head.record
        assert rec.pull == pull and rec.config["model_args"]["output"] == k
        with Dataset.open(data) as ds:
            assert rec.labels == ds.meta.rule(pull).model_dump(mode="json")  # its own rule: N m for the twist
        # the folds are the shared run's, each held out of every output together
        shared_held = set(sum(shared.record.fold_trials, []))
        assert set(sum(rec.fold_trials, [])) == set(along[pull]) <= shared_held
        model, info = load_checkpoint(head.fold(0).checkpoint)
        assert info["labels"]["f_max_norm_n"] == (0.2 if pull == "twist" else 35.0)
        x, force = torch.rand(3, 2, 3, 24, 32), torch.tensor([20.0, 40.0, 60.0])
        assert torch.equal(model(x, grip_force_n=force), whole(x, grip_force_n=force)[:, k])
        cv = head.cv()
        assert cv is not None and cv.trials == len(along[pull]) and "fg_line" in cv.baselines
    assert main(["evaluate", "--run", str(run / "heads" / "twist"), "--data", str(data)]) == 0
    assert " N m against the training mean " in capsys.readouterr().out
    assert main(["evaluate", "--run", str(run), "--data", str(data)]) == 1
    assert "RUN/heads/z, RUN/heads/y, RUN/heads/twist" in capsys.readouterr().err
    frames = [str(folder / "left.png"), str(folder / "right.png")]
    assert main(["predict", *frames, "--run", str(run / "heads" / "y"), "--grip-force", "40", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["prediction"]["pull"] == "y"
    assert main(["predict", *frames, "--run", str(run), "--grip-force", "40"]) == 1
    assert "predict one of them with its output's run" in capsys.readouterr().err
    wrench = ["--wrench", "0.5", "1", "0.001", "--grip-force", "40", "--json"]
    assert main(["predict", *frames, "--run", str(run), *wrench]) == 0  # its three outputs decide
    said = json.loads(capsys.readouterr().out)
    by_heads = [str(run / "heads" / p) for p in ("z", "y", "twist")]
    given = ["--run", by_heads[0], "--run-y", by_heads[1], "--run-twist", by_heads[2]]
    assert main(["predict", *frames, *given, *wrench]) == 0
    assert json.loads(capsys.readouterr().out) == said  # the same as its outputs' runs given one by one
    assert main(["predict", *frames, "--run", str(run), "--run-y", by_heads[1], *wrench]) == 1
    assert "gives them all; leave them out" in capsys.readouterr().err
    # resumed: every fold done, the heads written again as they were
    before = (run / "heads" / "y" / "cv.json").read_text()
    assert main(["train", "--data", str(data), *args, "--pull", "z,y,twist", "--out", str(run)]) == 0
    capsys.readouterr()
    assert (run / "heads" / "y" / "cv.json").read_text() == before
