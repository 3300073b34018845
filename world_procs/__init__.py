"""Worlds, their preprocessing and reward calculators, each runnable as its own process.

Rooms by family: `lattice` (the paper's grid and image worlds), `mujoco` (the robot worlds),
`vehicle` (the quadcopter and its MAVLink twin), `gym` (the Gymnasium bridge), `features` (the
feature-learning tasks), `trainer` (a person's reward), `nodes` (the processes). `registry`
lists the tasks, `base` is what every task is made of, `inprocess` steps one without a bus and
`check` tests one against the contract.
"""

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
