"""Worlds, their preprocessing and reward calculators, in rooms by family, each part runnable as its own process."""

from .base import Arrays, Preprocess, RewardCalc, Task, TaskNotFound, TaskSpec, World
from .registry import interface, make, names

__all__ = [
    "Arrays",
    "Preprocess",
    "RewardCalc",
    "Task",
    "TaskNotFound",
    "TaskSpec",
    "World",
    "interface",
    "make",
    "names",
]
