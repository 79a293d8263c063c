"""The F checker: shipped maps pass, a map missing a needed coordinate is caught with the right
RM transition named, the derived sets follow the geometry, and ``mapping=derived`` trains."""

import dataclasses
import subprocess
import sys

import gymnasium
import numpy as np
import pytest
from conftest import CONF, TINY

from rmsprl.app.build import build_runner
from rmsprl.envs import HALF_CHEETAH_ID, SWIMMER_ID, TWO_DOOR_ID
from rmsprl.envs.two_door import TWO_DOOR_MACHINE, TWO_DOOR_MAPPING
from rmsprl.errors import ConfigError
from rmsprl.reward_machines import ContextMapping
from rmsprl.reward_machines.derive import (
    ProbeSettings,
    derived_mapping,
    expert_mapping,
    probe_mapping,
    probes_for,
)
from rmsprl.reward_machines.probe import MappingProbe

# MuJoCo probing kept small: two short rollouts, a coarse sweep grid.
SMALL = ProbeSettings(rollouts=2, rollout_steps=30, grid_points=11, samples=16)
ENV_IDS = {"two_door": TWO_DOOR_ID, "swimmer": SWIMMER_ID, "halfcheetah": HALF_CHEETAH_ID}


@pytest.fixture(scope="module")
def envs():
    made = {case: gymnasium.make(env_id).unwrapped for case, env_id in ENV_IDS.items()}
    yield made
    for env in made.values():
        env.close()


def without(mapping: ContextMapping, pair: tuple[int, int], index: int) -> ContextMapping:
    """``mapping`` with coordinate ``index`` removed from ``mapping[pair]``."""
    entries = mapping.as_dict()
    entries[pair] = tuple(i for i in entries[pair] if i != index)
    return ContextMapping(entries, mapping.machine, mapping.context_dim)


@pytest.mark.parametrize("case", ["two_door", "swimmer", "halfcheetah"])
def test_shipped_maps_are_sufficient(envs, case):
    env = envs[case]
    report = probe_mapping(env, SMALL, env.context_mapping)
    assert report.violations == []
    assert all(row.observed > 0 for row in report.rows)  # every RM transition was exercised
    # Each derived set is contained in the supplement's (a larger one would be a violation).
    for row in report.rows:
        assert set(row.derived) <= set(row.expert), row.transition


@pytest.mark.parametrize(
    ("case", "pair", "index"),
    [("two_door", (2, 3), 1), ("two_door", (1, 5), 0), ("halfcheetah", (1, 2), 1)],
)
def test_a_removed_coordinate_is_caught_on_its_transition(envs, case, pair, index):
    env = envs[case]
    broken = without(env.context_mapping, pair, index)
    report = probe_mapping(env, SMALL, broken)
    assert [row.transition for row in report.violations] == [pair]
    row = report.violations[0]
    assert index in row.derived and row.status == "derived larger"
    # The example is real: the two contexts agree on the broken F(q, q') and the labelling
    # function sends the first to (q, q') and the second elsewhere.
    example = row.violation.example
    agree = list(broken[pair])
    np.testing.assert_array_equal(example.context[agree], example.other_context[agree])
    s, a, s_next = example.step
    q, q_next = pair
    machine = env.reward_machine
    assert machine.next_state(q, env.label(s, a, s_next, example.context)) == q_next
    other = machine.next_state(q, env.label(s, a, s_next, example.other_context))
    assert other == example.other_outcome != q_next


def test_derived_two_door_sets_follow_the_geometry(envs):
    report = probe_mapping(envs["two_door"], ProbeSettings())
    derived = report.derived
    # Staying in the start room happens exactly when a step does not reach the first door row,
    # whatever the doors: F(0,0) = ∅, although whether q0 is *left* for q1 or q5 depends on c[0].
    assert derived[(0, 0)] == () and derived[(0, 1)] == derived[(0, 5)] == (0,)
    # The box and the goal are fixed cells.
    assert derived[(1, 2)] == derived[(3, 4)] == ()
    # Onto the second door row without the key is death whatever c[1]: q1 depends on c[0] only.
    assert derived[(1, 1)] == derived[(1, 5)] == (0,)
    assert derived[(2, 3)] == (1,) and derived[(2, 2)] == (0,) and derived[(2, 5)] == (0, 1)
    assert derived[(3, 3)] == derived[(3, 5)] == (0, 1)
    # Every coordinate found has a one-coordinate witness on a probe.
    for row in report.rows:
        for i, witness in row.evidence.items():
            differ = np.flatnonzero(witness.context != witness.other_context)
            assert differ.tolist() == [i], (row.transition, i)
    assert derived == TWO_DOOR_MAPPING.as_dict()  # the tool agrees with the supplement here


def test_only_reachable_rm_states_are_probed_on_the_grid(envs):
    env = envs["two_door"]
    probes = env.unwrapped.probe_set(ProbeSettings())
    probe = MappingProbe(TWO_DOOR_MACHINE, env.unwrapped.label, probes, 0, 2, 32)
    rows_of_q0 = {probes.steps[t][0][1] for t in np.flatnonzero(probe.reachable[0])}
    assert rows_of_q0 == set(range(31, 40))  # q0 never leaves the start room
    # Probed everywhere, q0 just below the second door row would make F(0,0) depend on c[1]
    # (door2 keeps q0, a wall kills): a state no episode reaches.
    everywhere = dataclasses.replace(probes, start=None)
    report = MappingProbe(TWO_DOOR_MACHINE, env.unwrapped.label, everywhere, 0, 2, 32).report()
    assert report.derived[(0, 0)] == (1,)


def test_probing_is_seeded(envs):
    env = envs["swimmer"]
    broken = without(env.context_mapping, (1, 2), 0)
    first, again = (probe_mapping(env, SMALL, broken) for _ in range(2))
    assert first.derived == again.derived
    a, b = first.violations[0].violation.example, again.violations[0].violation.example
    np.testing.assert_array_equal(a.context, b.context)
    assert a.step[0] == b.step[0] and a.step[2] == b.step[2]
    other = probe_mapping(env, dataclasses.replace(SMALL, seed=1), broken)
    assert other.derived == first.derived  # a different seed probes differently, same answer


def test_terminal_self_loops_are_skipped(envs):
    report = probe_mapping(envs["swimmer"], SMALL, envs["swimmer"].context_mapping)
    assert report.skipped == [(2, 2)]
    assert (2, 2) not in report.derived


def test_check_command_exits_1_and_names_the_transition(tmp_path):
    broken = "{0-0:[],0-1:[0],0-5:[0],1-1:[0],1-2:[],1-5:[0],2-2:[0],2-3:[],2-5:[0,1],3-3:[0,1],"
    broken += "3-4:[],3-5:[0,1]}"
    command = [sys.executable, "-m", "rmsprl.app.check_mapping", "case=two_door"]
    run = dict(cwd=CONF.parent.parent, capture_output=True, text=True, timeout=120)
    result = subprocess.run([*command, f"case.mapping={broken}"], **run)
    assert result.returncode == 1, result.stderr
    violations = result.stdout.split("VIOLATIONS")[1].splitlines()[1:]
    assert [line.split()[0] for line in violations if line.startswith("  (")] == ["(2,3)"]
    assert "-> (2,3)" in result.stdout and "-> (2,5)" in result.stdout
    shipped = subprocess.run(command, **run)
    assert shipped.returncode == 0, shipped.stdout + shipped.stderr
    assert "no violations" in shipped.stdout
    bad = subprocess.run([*command, "mapping.probe.pairs=0"], **run)
    assert bad.returncode == 2 and "mapping.probe.pairs: must be an integer >= 1" in bad.stdout


def test_bad_probe_settings_name_the_field(envs):
    with pytest.raises(ConfigError, match=r"^mapping\.probe\.base_contexts: must be"):
        derived_mapping(envs["two_door"], {"base_contexts": 0})
    with pytest.raises(ConfigError, match=r"^mapping\.probe\.pair: unknown setting"):
        derived_mapping(envs["two_door"], {"pair": 3})


def test_expert_mapping_takes_case_mapping_or_the_envs(envs):
    env = envs["two_door"]
    assert expert_mapping(env) is env.context_mapping
    entries = {f"{q}-{q2}": [0, 1] for q, q2 in TWO_DOOR_MACHINE.rm_transitions}
    assert expert_mapping(env, entries) == ContextMapping.full(TWO_DOOR_MACHINE, 2)
    with pytest.raises(ConfigError, match=r"^case\.mapping\.context_mapping: no entry"):
        expert_mapping(env, {"0-1": [0]})


def test_mapping_derived_builds_and_runs(compose_config, tmp_path):
    expert = build_runner(compose_config(*TINY), tmp_path / "expert")
    assert expert.teacher.mapping is TWO_DOOR_MAPPING
    cfg = compose_config("mapping=derived", *TINY)
    runner = build_runner(cfg, tmp_path / "derived")
    mapping = runner.teacher.mapping
    assert isinstance(mapping, ContextMapping) and mapping.machine == TWO_DOOR_MACHINE
    assert mapping.as_dict() == TWO_DOOR_MAPPING.as_dict()
    assert len(runner.run()) == 3
    assert (tmp_path / "derived" / "metrics.csv").exists()


def test_mapping_derived_ignores_case_mapping_and_refuses_bad_settings(compose_config, tmp_path):
    cfg = compose_config("mapping=derived", "case=swimmer", "case.mapping={0-0:[0,1]}")
    cfg.mapping.probe.update(rollouts=1, rollout_steps=20, grid_points=5, samples=8)
    mapping = build_runner(cfg, tmp_path / "a").teacher.mapping
    assert mapping[(0, 0)] == (1,) and mapping[(1, 2)] == (0,)
    with pytest.raises(ConfigError, match=r"^mapping\.probe\.pairs: must be an integer >= 1"):
        build_runner(compose_config("mapping=derived", "mapping.probe.pairs=0"), tmp_path / "b")


def test_an_env_without_a_probe_set_is_refused_naming_the_env():
    with pytest.raises(ConfigError, match=r"^env: CartPoleEnv has no probe_set\(settings\)"):
        probes_for(gymnasium.make("CartPole-v1").unwrapped, ProbeSettings())


def test_a_training_run_does_not_import_the_command_line_tool():
    command = "import sys, rmsprl.__main__; print('rmsprl.app.check_mapping' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", command], capture_output=True, text=True)
    assert result.stdout.strip() == "False", result.stderr


def test_the_reward_machines_and_teachers_import_no_hydra():
    command = (
        "import sys, rmsprl.reward_machines.derive, rmsprl.teachers; "
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('hydra', 'omegaconf')))"
    )
    result = subprocess.run([sys.executable, "-c", command], capture_output=True, text=True)
    assert result.stdout.strip() == "[]", result.stderr
