"""Each config key declared once: the schemas every group option extends, and their docs."""

import dataclasses

import pytest
from conftest import CONF
from omegaconf import OmegaConf

from rmsprl import schema

OPTIONS = [
    (group, path.stem)
    for group in ("teacher", "env", "learner")
    for path in sorted((CONF / group).glob("*.yaml"))
]
ALL_SCHEMAS = [cls for schemas in schema.SCHEMAS.values() for cls in schemas.values()]
NESTED = [schema.GaussianConfig, schema.OptimizerConfig, schema.BoxCellsConfig]


@pytest.mark.parametrize("cls", ALL_SCHEMAS + NESTED, ids=lambda c: c.__name__)
def test_every_key_of_every_schema_has_its_documentation(cls):
    keys = [f.name for f in dataclasses.fields(cls) if not f.name.startswith("_")]
    docs = schema.field_docs(cls)
    assert [k for k in keys if not docs.get(k)] == []


@pytest.mark.parametrize(("group", "option"), OPTIONS, ids=[f"{g}={o}" for g, o in OPTIONS])
def test_every_group_option_is_typed_by_a_schema(compose_config, group, option):
    """(env=<case> is the case's env: ``env: ${case}`` in conf/config.yaml.)"""
    cfg = compose_config(f"case={option}" if group == "env" else f"{group}={option}")
    node_type = OmegaConf.get_type(cfg[group])
    assert node_type in ALL_SCHEMAS
    # The schema's target is the option's: a schema is chosen by the file, not by the target.
    assert cfg[group]._target_ == dataclasses.fields(node_type)[0].default


def test_the_runner_and_the_evaluation_are_typed(compose_config):
    cfg = compose_config()
    assert OmegaConf.get_type(cfg.runner) is schema.RunnerConfig
    assert OmegaConf.get_type(cfg.evaluation) is schema.EvaluationConfig


def test_field_docs_read_the_string_below_each_field_and_inherit():
    docs = schema.field_docs(schema.SbxSACConfig)
    assert docs["updates_per_call"].startswith("gradient steps per jitted call")
    assert docs["learning_rate"] == "Adam's learning rate, every network"  # from SACConfig
    assert "\n" not in docs["updates_per_call"]
