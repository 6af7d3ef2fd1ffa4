"""Walking references: footstep plans, Kajita's ZMP preview control on the cart-table model,
swing-sole trajectories and the contact schedule (docs/walking.md). Pure computation used by the
scenario; a controller never imports it."""

from wbc.gait.footsteps import (Footstep, Pose2, Reach, StepParameters, check_reach, explicit_footholds,
                                footsteps, parametric_footholds)
from wbc.gait.preview import CartTableTrajectory, PreviewGains, cart_table, preview_com, preview_gains
from wbc.gait.schedule import PHASES, FootSchedule, Phase, foot_schedule
from wbc.gait.swing import SwingTrajectory
from wbc.gait.walk import Generator, Timing, Walk, build_walk

__all__ = ["CartTableTrajectory", "FootSchedule", "Footstep", "Generator", "PHASES", "Phase", "Pose2",
           "PreviewGains", "Reach", "StepParameters", "SwingTrajectory", "Timing", "Walk", "build_walk",
           "cart_table", "check_reach", "explicit_footholds", "foot_schedule", "footsteps",
           "parametric_footholds", "preview_com", "preview_gains"]
