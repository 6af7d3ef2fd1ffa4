"""The shared task interface consumed by every controller."""

from wbc.tasks.com import CentroidalTask
from wbc.tasks.foot import FootContactTask
from wbc.tasks.hand import HandTask
from wbc.tasks.posture import PostureTask
from wbc.tasks.taskset import TaskSet
from wbc.tasks.trajectory import Segment, Trajectory

__all__ = ["CentroidalTask", "FootContactTask", "HandTask", "PostureTask", "Segment", "TaskSet", "Trajectory"]
