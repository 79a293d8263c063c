"""Case 3 of the supplement: the customised HalfCheetah, its reward machine and its mapping F."""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium.envs.mujoco.half_cheetah_v5 import HalfCheetahEnv

from rmsprl.envs.mujoco_base import ContextualMujocoEnv, load_model_env
from rmsprl.reward_machines import ContextMapping, RewardMachine, RewardMachineWrapper

# Context: the x positions of flags 1, 2 and 3.
CONTEXT_LOW = (0.5, 2.0, 3.5)
CONTEXT_HIGH = (4.0, 7.0, 10.0)

HALF_CHEETAH_MACHINE = RewardMachine(
    n_states=5,
    initial_state=0,
    goal_states=frozenset({4}),
    sink_states=frozenset(),
    transitions=(
        (0, "past_flag_1", 1),
        (1, "past_flag_2", 2),
        (2, "back_past_flag_1", 3),
        (3, "past_flag_3", 4),
    ),
    rewards={(0, 1): 10.0, (1, 2): 100.0, (2, 3): 500.0, (3, 4): 1000.0},
    state_names=("start", "past flag 1", "past flag 2", "back past flag 1", "past flag 3"),
)

HALF_CHEETAH_MAPPING = ContextMapping(
    {
        (0, 0): (0,),
        (0, 1): (0,),
        (1, 1): (1,),
        (1, 2): (1,),
        (2, 2): (0,),
        (2, 3): (0,),
        (3, 3): (2,),
        (3, 4): (2,),
    },
    machine=HALF_CHEETAH_MACHINE,
    context_dim=3,
)


class ContextualHalfCheetahEnv(ContextualMujocoEnv):
    """The labelled contextual MDP of Case 3 (Gymnasium's HalfCheetah v5), without the RM.

    Positions are kept in the observation: ``[qpos (9), qvel (9), context (3)]``; the other
    HalfCheetah arguments are Gymnasium's defaults. The reward is the control cost only, not
    the forward reward. The x the labels use is ``qpos[0]``, the torso's x.
    """

    reward_machine = HALF_CHEETAH_MACHINE
    context_mapping = HALF_CHEETAH_MAPPING

    def __init__(self, render_mode: str | None = None) -> None:
        super().__init__(CONTEXT_LOW, CONTEXT_HIGH, render_mode)

    def _make_inner(self, render_mode: str | None) -> HalfCheetahEnv:
        return load_model_env(HalfCheetahEnv)(
            exclude_current_positions_from_observation=False, render_mode=render_mode
        )

    @staticmethod
    def label(
        state: float, action: np.ndarray, next_state: float, context: np.ndarray
    ) -> frozenset[str]:
        """L_c(x, a, x'): "past_flag_i" when x' > c[i-1]; "back_past_flag_1" when x' < c[0].

        A pure function of its arguments; only ``next_state`` and the context matter. Several
        "past" propositions can hold at once; the RM takes one transition per step.
        """
        labels = []
        if next_state > context[0]:
            labels.append("past_flag_1")
        elif next_state < context[0]:
            labels.append("back_past_flag_1")
        if next_state > context[1]:
            labels.append("past_flag_2")
        if next_state > context[2]:
            labels.append("past_flag_3")
        return frozenset(labels)


def make_half_cheetah(product: bool = False, render_mode: str | None = None) -> gymnasium.Env:
    """The HalfCheetah env with its reward machine; ``product=True`` gives the product MDP."""
    return RewardMachineWrapper(
        ContextualHalfCheetahEnv(render_mode=render_mode), HALF_CHEETAH_MACHINE, product=product
    )
