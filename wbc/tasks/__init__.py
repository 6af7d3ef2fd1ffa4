"""The shared task interface consumed by every controller (docs/tasks.md)."""

from wbc.tasks.base import Task
from wbc.tasks.com import ComTask
from wbc.tasks.foot import FootContactTask
from wbc.tasks.hand import HandTask
from wbc.tasks.momentum import MomentumTask
from wbc.tasks.posture import PostureTask
from wbc.tasks.stack import Stack
from wbc.tasks.taskset import TaskSet
from wbc.tasks.trajectory import Segment, Trajectory
from wbc.tasks.trunk import TrunkTask

__all__ = ["ComTask", "FootContactTask", "HandTask", "MomentumTask", "PostureTask", "Segment", "Stack", "Task",
           "TaskSet", "Trajectory", "TrunkTask"]
