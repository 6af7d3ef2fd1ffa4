"""The robot model for both engines: description, Pinocchio model, per-step state, MuJoCo bridge."""

from wbc.model.bridge import Bridge
from wbc.model.description import RobotDescription, load_description, models_dir
from wbc.model.robot import Robot
from wbc.model.state import RobotState

__all__ = ["Bridge", "Robot", "RobotDescription", "RobotState", "load_description", "models_dir"]
