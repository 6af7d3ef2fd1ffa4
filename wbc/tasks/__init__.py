"""The shared task interface consumed by every controller (docs/tasks.md)."""

from wbc.tasks.base import Task
from wbc.tasks.com import ComTask
from wbc.tasks.foot import FootContactTask
from wbc.tasks.hand import HandTask
from wbc.tasks.momentum import MomentumTask
from wbc.tasks.posture import PostureTask
from wbc.tasks.schedule import ContactSchedule, FootPhases, PhaseSpec, SwingTarget
from wbc.tasks.sole_trajectory import SoleTrajectory, SwingTrajectory
from wbc.tasks.stack import Stack
from wbc.tasks.swing import SwingSpec, SwingTask
from wbc.tasks.taskset import TaskSet
from wbc.tasks.trajectory import Segment, Trajectory
from wbc.tasks.trunk import TrunkTask

__all__ = ["ComTask", "ContactSchedule", "FootContactTask", "FootPhases", "HandTask", "MomentumTask", "PhaseSpec",
           "PostureTask", "Segment", "SoleTrajectory", "Stack", "SwingSpec", "SwingTarget", "SwingTask",
           "SwingTrajectory", "Task", "TaskSet", "Trajectory", "TrunkTask"]
