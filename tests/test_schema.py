"""Each config key declared once: the schemas every group option extends, and their docs."""

import dataclasses
import re

import pytest
from conftest import CONF, REPO
from omegaconf import OmegaConf

from rmsprl import choices, schema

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


@pytest.mark.parametrize(("field", "kind"), list(choices.CHOICES.items()))
def test_a_teacher_choice_is_a_type_hydra_checks_as_it_composes(compose_config, field, kind):
    """A self-paced teacher's choice off its type is refused as the config is composed, with
    the allowed values; each allowed one composes, and reaches the teacher as its member."""
    base = ["teacher=rm_sprl"]
    for value in kind:
        cfg = compose_config(*base, f"teacher.{field}={value}")
        assert cfg.teacher[field] is value
    with pytest.raises(Exception) as err:
        compose_config(*base, f"teacher.{field}=bogus")
    causes, cause = [], err.value
    while cause is not None:
        causes.append(str(cause))
        cause = cause.__cause__
    allowed = ", ".join(kind)
    assert any(f"Invalid value 'bogus', expected one of [{allowed}]" in c for c in causes), causes


@pytest.mark.parametrize(("field", "kind"), list(choices.CHOICES.items()))
def test_a_teacher_built_from_python_refuses_a_choice_in_one_line(field, kind):
    from test_self_paced import make_teacher

    from rmsprl.errors import ConfigError

    with pytest.raises(ConfigError) as err:
        make_teacher(**{field: "bogus"})
    assert err.value.field == field
    assert err.value.message == f"got 'bogus'; allowed: {', '.join(sorted(kind))}"


def test_every_choice_the_docs_and_the_configs_name_exists():
    """`teacher.<choice>=<value>` in the README and docs/, and every choice the protocols and
    the teacher files set, is a value of the choice's type."""
    named = []
    for page in [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]:
        named += re.findall(r"teacher\.(\w+)=(\w+)", page.read_text())
    for path in sorted(CONF.glob("**/*.yaml")):
        node = OmegaConf.to_container(OmegaConf.load(path))
        named += list(_choices_in(node))
    checked = [(f, v) for f, v in named if f in choices.CHOICES]
    assert len(checked) >= 10  # the protocols' and teachers' files are read
    assert [(f, v) for f, v in checked if v not in set(choices.CHOICES[f])] == []


def _choices_in(node):
    """(key, value) of every string value under a choice's key, nested maps included (the
    protocol's alpha_performance: {episode: abs, rm: clip}); interpolations left out."""
    if isinstance(node, dict):
        for key, value in node.items():
            if key in choices.CHOICES:
                values = value.values() if isinstance(value, dict) else [value]
                yield from ((key, v) for v in values if isinstance(v, str) and "${" not in v)
            else:
                yield from _choices_in(value)
    elif isinstance(node, list):
        for value in node:
            yield from _choices_in(value)
