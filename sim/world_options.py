"""Options of the pybullet world (:class:`~sim.world.World`): stepping, solver, contacts."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from robots.finger import FingerSpec
from robots.kinematics import READY_Q
from sim.exceptions import OptionsError
from sim.noise import NoiseModel

#: How far [m] the collision surface of a box, cylinder, sphere or convex mesh lies
#: outside its true solid: each collides as its convex hull grown by this ball (Bullet's
#: collision margin), a skin that takes part of the solver's sinking. Measured over 44
#: episodes (4 strategies; box, cylinder, sphere and the 8 convex test objects; seed 0,
#: 120 s): with the solids as they are (margin 0) the distal link went 0.12-0.22 mm into
#: superquadrics in 7 of 16 episodes, and on another seed 0.28 mm into a box's corner as
#: a pressed edge slid off it (a box on a box collides sharp, by Bullet's box-box test,
#: whatever the margin); with this skin it sank at most 0.19 mm into the skin, 0.086 mm
#: into a true solid. The skin moves contacts out by itself: the paper's cylinder
#: (``explorer reproduce``) gives 0.37 mm of contact error with none, 0.43 mm with 0.1 mm,
#: 0.66 mm with 0.2 mm and 0.70 mm with 0.3 mm (the paper: 0.5 mm), which is why it is
#: no thicker. Bullet's default margin (1 mm) rounds a primitive box or cylinder *inside*
#: its true solid (a corner 0.73 mm short), which is why neither is a Bullet primitive.
OBJECT_SKIN = 0.1e-3

#: ``setPhysicsEngineParameter`` keywords that :attr:`WorldOptions.engine` may set.
ENGINE_PARAMETERS = ("erp", "frictionERP", "contactBreakingThreshold", "solverResidualThreshold",
                     "useSplitImpulse", "splitImpulsePenetrationThreshold", "contactSlop",
                     "constraintSolverType", "globalCFM", "warmStartingFactor")



@dataclass(frozen=True)
class WorldOptions:
    """Options of :class:`World`.

    Attributes:
        time_step: fixed physics step [s].
        gui: open pybullet's GUI instead of DIRECT.
        q_start: arm configuration at reset (7,) [rad].
        finger: the finger's description.
        noise: sensor noise model.
        gravity: gravitational acceleration [m/s^2] (along -z).
        friction: lateral friction coefficient of the finger and objects [-].
        position_gain: pybullet position-motor gain of the arm [-].
        velocity_gain: pybullet velocity gain of the arm [-].
        solver_iterations: iterations of pybullet's constraint solver per step
            (``numSolverIterations``; pybullet's default is 50). Too few leave the
            contact between the light distal link and an object pressed on by the
            heavy, stiffly driven arm unconverged: the link sinks in (7.7 mm at 50 in
            ``explorer bench sinking``'s tilted push). The solver stops once its
            residual is small, so iterations cost little out of hard contacts.
        contact_erp: share [-] of a contact's penetration the solver corrects per
            step (``contactERP``, in (0, 1]; None: pybullet's default, which is lower).
        sub_steps: pybullet sub-steps per time step (``numSubSteps``; 0: none). A
            link swinging or sliding onto an edge sank up to 0.9 mm into it in one
            step with none, up to 0.21 mm with 4 on primitives and convex meshes (0.48
            mm on concave triangle meshes, as they collided then; 0.015 mm there with 8, at
            1.6x the cost).
            A count that changes from step to step changes the arm's tracking (its
            motors act every sub-step) and shakes the finger: it stays fixed.
        contact_stiffness: contact stiffness [N/m] of the finger links, the objects
            and the table (``changeDynamics``); None keeps pybullet's rigid contacts
            (penetration corrected by ERP). Set with ``contact_damping``.
        contact_damping: contact damping [N s/m] with ``contact_stiffness``.
        arm_effort_scale: the arm's motor force limits as a fraction of the
            Panda's effort limits (1: the URDF's) [-].
        object_skin: how far [m] a box, cylinder, sphere or convex mesh object's
            collision surface lies outside its true solid (see
            :data:`OBJECT_SKIN`, the default, for what it is for).
        engine: further ``setPhysicsEngineParameter`` keywords as ``(name, value)``
            pairs (names in :data:`ENGINE_PARAMETERS`), for experiments.

    """

    time_step: float = 1.0 / 240.0
    gui: bool = False
    q_start: tuple[float, ...] = READY_Q
    finger: FingerSpec = field(default_factory=FingerSpec)
    noise: NoiseModel = field(default_factory=NoiseModel)
    gravity: float = 9.81
    friction: float = 0.5
    position_gain: float = 0.3
    velocity_gain: float = 1.0
    solver_iterations: int = 800
    contact_erp: float | None = 0.8
    sub_steps: int = 4
    contact_stiffness: float | None = None
    contact_damping: float | None = None
    arm_effort_scale: float = 1.0
    object_skin: float = OBJECT_SKIN
    engine: tuple[tuple[str, float | int], ...] = ()

    def __post_init__(self) -> None:
        if not (math.isfinite(self.object_skin) and 0.0 <= self.object_skin <= 0.005):
            raise OptionsError(f"object_skin must be in [0, 5] mm [m], got {self.object_skin!r}")
        if not (math.isfinite(self.time_step) and 0.0 < self.time_step <= 0.02):
            raise OptionsError(f"time_step must be in (0, 0.02] s, got {self.time_step!r}")
        if len(self.q_start) != 7:
            raise OptionsError(f"q_start needs 7 joint angles [rad], got {self.q_start!r}")
        for name, lo in (("solver_iterations", 1), ("sub_steps", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < lo:
                raise OptionsError(f"{name} must be an integer >= {lo}, got {value!r}")
        if self.contact_erp is not None and not (
                math.isfinite(self.contact_erp) and 0.0 < self.contact_erp <= 1.0):
            raise OptionsError(f"contact_erp must be in (0, 1], got {self.contact_erp!r}")
        if (self.contact_stiffness is None) != (self.contact_damping is None):
            raise OptionsError("contact_stiffness and contact_damping go together, got "
                               f"{self.contact_stiffness!r} and {self.contact_damping!r}")
        for name in ("contact_stiffness", "contact_damping", "arm_effort_scale"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0.0):
                raise OptionsError(f"{name} must be positive and finite, got {value!r}")
        engine = tuple((str(k), v if isinstance(v, int) else float(v)) for k, v in self.engine)
        unknown = sorted({k for k, _ in engine} - set(ENGINE_PARAMETERS))
        if unknown:
            raise OptionsError(f"unknown engine parameters {unknown}; known: "
                               f"{', '.join(ENGINE_PARAMETERS)}")
        object.__setattr__(self, "engine", engine)
