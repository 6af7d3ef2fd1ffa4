"""A scenario as data: the experiment a run executes, every value checked and resolved
(:func:`wbc.scenario.load.parse_scenario` builds it; docs/scenario-format.md documents it)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from wbc.model.description import RobotDescription
from wbc.tasks.com import ComSpec
from wbc.tasks.hand import HandSpec


@dataclass(frozen=True)
class Initial:
    posture: str
    joints: dict[str, float]          # the full joint map (posture + overrides) [rad]


@dataclass(frozen=True)
class Feet:
    mode: str                         # "weld" (fixed, as in the paper) or "contact"
    friction: float                   # Coulomb μ for the controller's cones and for MuJoCo contact
    weld_solref: tuple[float, float]
    weld_solimp: tuple[float, float, float, float, float]
    cone: str = "pyramidal"           # MuJoCo friction cone of the contacts ("pyramidal" or "elliptic")
    impratio: float = 1.0             # MuJoCo frictional-to-normal impedance ratio (elliptic cones)


@dataclass(frozen=True)
class TerrainBox:
    """A box of the terrain (a step; rotated, a slope), a world geom of the plant."""

    center: tuple[float, float, float]       # [m], world
    half_size: tuple[float, float, float]    # [m]
    rotation: tuple[float, float, float]     # rotation vector [rad], world axes


@dataclass(frozen=True)
class Wall:
    kind: str                         # "none", "spring" (virtual spring) or "geom" (MuJoCo contact)
    hand: str
    axis: int                         # world axis of the wall normal (0, 1, 2)
    sign: float                       # +1: the hand pushes towards +axis
    stiffness: float                  # [N/m] (spring)
    damping: float                    # [N s/m] (spring, only while in contact)
    gap: float                        # wall surface minus initial hand point along the normal [m]


@dataclass(frozen=True)
class Push:
    body: str
    start: float
    duration: float
    force: tuple[float, float, float]     # world frame [N], applied at the body origin + point
    point: tuple[float, float, float]     # in the body frame [m]


@dataclass(frozen=True)
class Noise:
    seed: int
    q_std: float                      # [rad] on the joint angles
    v_std: float                      # [rad/s]
    force_std: float                  # [N] measured hand force


@dataclass(frozen=True)
class Payload:
    """A point mass carried by a body of the plant only (the controller's model does not know it)."""

    body: str
    mass: float                           # [kg]
    point: tuple[float, float, float]     # in the body frame [m]


@dataclass(frozen=True)
class Disturbances:
    pushes: tuple[Push, ...] = ()
    noise: Noise | None = None
    inertia_scale: dict[str, float] = field(default_factory=dict)   # controller model only
    payload: Payload | None = None        # plant only


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    source: str
    robot: RobotDescription
    duration: float
    dt: float
    control_every: int
    torque_limit: float | None
    initial: Initial
    feet: Feet
    wall: Wall
    switch_time: float | None
    task_specs: tuple                 # one spec per task, in the task set's order (wbc.scenario.tasks)
    disturbances: Disturbances
    controllers: dict[str, dict[str, Any]]
    hash: str
    raw: dict[str, Any] = field(repr=False)
    time_limit: float | None = None     # [s] wall-clock limit of a run (wbc.time_limit); None: the default
    # controller -> its task specs where [controllers.<name>.tasks] sets its own gains and weights
    controller_tasks: dict[str, tuple] = field(default_factory=dict)
    contacts: tuple = ()                # the schedule: wbc.tasks.schedule.FootPhases per foot that leaves stance
    contact_force_max: float | None = None   # [N] the soles' normal-force bound; None: 3 × the robot's weight
    terrain: tuple[TerrainBox, ...] = ()     # [[terrain]] boxes beside the floor
    walk: Any = field(default=None, compare=False)   # the [walk] table's WalkSetup (wbc.scenario.walk), or None

    @property
    def contacts_change(self) -> bool:
        """True if some foot leaves stance during the run."""
        return bool(self.contacts)

    @property
    def n_steps(self) -> int:
        return int(round(self.duration / self.dt))

    def specs(self, kind: str) -> tuple:
        """The task specs of one kind (``"hand"``, ``"com"``, …), in order."""
        return tuple(s for s in self.task_specs if s.kind == kind)

    @property
    def com(self) -> ComSpec:
        return self.specs("com")[0]

    @property
    def hands(self) -> dict[str, HandSpec]:
        return {s.name: s for s in self.specs("hand")}

    def controller_config(self, name: str) -> dict[str, Any]:
        return dict(self.controllers.get(name, {}))

    def tasks_for(self, controller: str) -> tuple:
        """The task specs controller ``controller`` runs with: the scenario's, with the gains and
        weights of its own ``[controllers.<name>.tasks]`` table if it has one."""
        return self.controller_tasks.get(controller, self.task_specs)
