"""The variants registry is the one list the reproduction, the tables and the configs agree on."""
from pathlib import Path

import pytest

from spirob_predictor import variants
from spirob_predictor.apps import reproduce
from spirob_predictor.config import ConfigError, ExperimentConfig, model_types
from spirob_predictor.evaluation import tables
from spirob_predictor.models.heads import HEADS

CONFIGS = Path(__file__).resolve().parents[2] / "config" / "train"


@pytest.mark.parametrize("name", variants.TRAINED)
def test_every_trained_variant_has_its_config_and_a_registered_head(name):
    cfg = ExperimentConfig.load(CONFIGS / f"{name}.yaml")
    assert cfg.model.type in HEADS


@pytest.mark.parametrize("name", variants.names("ablation"))
def test_an_ablation_is_flow_with_one_stated_override(name):
    base, overrides = variants.ablation_of(CONFIGS / f"{name}.yaml")
    assert base == "flow"
    assert len(overrides) == 1 and len(next(iter(overrides.values()))) == 1
    ablated, full = ExperimentConfig.load(CONFIGS / f"{name}.yaml"), ExperimentConfig.load(CONFIGS / "flow.yaml")
    differ = {section for section in ("data", "model", "physics", "train", "sampling")
              if getattr(ablated, section) != getattr(full, section)}
    assert differ == set(overrides)


def test_reproduce_and_tables_take_their_lists_from_the_registry():
    assert reproduce.MODELS == variants.TRAINED
    assert set(tables.MODELS) | set(tables.ABLATIONS) == set(variants.TRAINED)
    assert all(tables.VARIANTS[name] for name in tables.HELDOUT_VARIANTS)


def test_quick_ablation_configs_apply_the_ablations_own_override():
    settings = reproduce.Settings(scenarios=["friction_variation"], models=list(reproduce.MODELS), quick=True)
    short, path = reproduce.model_config(settings, "flow_short_history", "friction_variation")
    assert path.name == "flow_tiny.yaml" and short.data.history_steps == 2
    no_physics, _ = reproduce.model_config(settings, "flow_no_physics", "friction_variation")
    assert no_physics.model.use_physics is False
    with pytest.raises(reproduce.ReproduceError, match="unknown model"):
        reproduce.model_config(settings, "gan", "friction_variation")


def test_model_types_are_the_heads_and_the_reference(tmp_path):
    assert set(model_types()) == {*HEADS, "physics"}
    assert {t.name for t in variants.MODEL_TYPES if t.head is None} == {"physics"}
    bad = tmp_path / "bad.yaml"
    bad.write_text("model:\n  type: gan\n")
    with pytest.raises(ConfigError, match="gan"):
        ExperimentConfig.load(bad)
