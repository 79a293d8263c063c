"""Teachers: who picks the training contexts (SPEC §2), and what they learn from: the episodes
the curriculum's env wrapper records (``episodes``)."""

from rmsprl.teachers.alp_gmm import ALPGMMTeacher
from rmsprl.teachers.base import Teacher
from rmsprl.teachers.default import DefaultTeacher
from rmsprl.teachers.goal_gan import GoalGANTeacher
from rmsprl.teachers.self_paced import ESTIMATORS, SelfPacedTeacher

__all__ = [
    "ESTIMATORS",
    "ALPGMMTeacher",
    "DefaultTeacher",
    "GoalGANTeacher",
    "SelfPacedTeacher",
    "Teacher",
]
