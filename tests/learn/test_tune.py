"""``lad tune``: Optuna trials share a study through a storage, poor trials are pruned from their per-epoch
validation loss, and the best configuration retrains with ``lad train --config``."""

from __future__ import annotations

import optuna
import yaml

from lad.apps.cli import main
from lad.learn.inputs import load_training_data
from lad.learn.run import read_config
from lad.learn.train import TrainConfig
from lad.learn.tune import tune_glad


def test_tuning_writes_a_best_config_that_lad_train_reads(small_dataset, tmp_path, capsys):
    out = tmp_path / "tune"
    assert main(["tune", str(small_dataset), "--model", "glad", "--trials", "2", "--epochs", "1", "--patience", "1",
                 "--max-train-samples", "200", "--out", str(out)]) == 0
    best = yaml.safe_load((out / "best.yaml").read_text())
    assert best["model"] == "glad" and best["train"]["max_epochs"] == 1 and best["tuned"]["trial"] in (0, 1)
    study = optuna.load_study(study_name="glad", storage=f"sqlite:///{out / 'study.db'}")
    assert len(study.trials) == 2  # what optuna-dashboard reads
    run = tmp_path / "run"
    assert main(["train", str(small_dataset), "--config", str(out / "best.yaml"), "--out", str(run)]) == 0
    assert read_config(run)["glad"] == best["glad"]


def test_workers_share_a_journal_study_and_hyperband_prunes(small_dataset, tmp_path):
    data = load_training_data(small_dataset)
    journal = f"journal:{tmp_path / 'journal.log'}"
    train = TrainConfig(max_epochs=4, patience=4, max_train_samples=100)
    first = tune_glad(data, tmp_path / "a", trials=5, storage=journal, train=train)
    second = tune_glad(data, tmp_path / "b", trials=3, storage=journal, train=train, seed=1)
    assert first["trials"] == 5 and second["trials"] == 8
    study = optuna.load_study(study_name="glad", storage=optuna.storages.journal.JournalStorage(
        optuna.storages.journal.JournalFileBackend(str(tmp_path / "journal.log"))))
    reported = [t for t in study.trials if t.intermediate_values]
    assert all(len(t.intermediate_values) <= 4 for t in reported) and len(reported) == 8
    assert second["pruned"] >= 1  # Hyperband stopped at least one trial before its last epoch


def test_tuning_with_the_jax_backend_prunes_and_its_best_config_retrains_with_jax(small_dataset, tmp_path):
    data = load_training_data(small_dataset)
    train = TrainConfig(max_epochs=3, patience=3, max_train_samples=100, backend="jax", batch_size=32)
    result = tune_glad(data, tmp_path / "tune", trials=3, train=train)
    assert result["trials"] == 3 and result["complete"] >= 1
    best = yaml.safe_load((tmp_path / "tune" / "best.yaml").read_text())
    assert best["train"]["backend"] == "jax"
    run = tmp_path / "run"
    assert main(["train", str(small_dataset), "--config", str(tmp_path / "tune" / "best.yaml"), "--epochs", "1",
                 "--out", str(run)]) == 0
    assert (run / "model.npz").exists() and (run / "model.onnx").exists() and not (run / "checkpoint.pt").exists()
