"""Worlds, their preprocessing and reward calculators, each runnable as its own process."""

from .base import Arrays, Preprocess, RewardCalc, Task, World
from .registry import TaskNotFound, make, names

__all__ = ["Arrays", "Preprocess", "RewardCalc", "Task", "World", "TaskNotFound", "make", "names"]
