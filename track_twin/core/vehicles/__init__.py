r"""Vehicle models of the paper's 2D family: linear multibody systems in the vertical plane.

Every builder returns one frozen :class:`VehicleModel` (M, C, K, gravity load, wheel DOFs and
positions) that the coupled passage solver consumes, and :func:`modes` gives its
eigenfrequencies and mode shapes.

Models (the paper's Fig. 3 family)
----------------------------------
``moving-force``
    No DOF: a constant wheel load travelling along the rail.
``moving-mass`` (1/2 axle)
    One DOF, the wheel (half a wheelset), loaded by its weight plus the static load it carries.
``quarter-bogie`` (1/4 bogie)
    Wheel + sprung mass on the primary suspension (k₁, c₁); the sprung mass may carry a further
    static load (e.g. its share of the car body, without inertia).
``half-bogie`` (1/2 bogie)
    Bogie bounce and pitch on two wheels through two primary suspensions; carries its share of
    the car body as a static load at the bogie centre.
``half-vehicle`` (1/2 vehicle)
    Car body bounce + pitch on two bogies (bounce + pitch each) through the secondary
    suspension, four wheels through the primary suspension: 10 DOFs.
``train``
    A consist of uncoupled 1/2-vehicle models (the 2D model has no inter-car coupling) at the
    real axle positions of the ICE3/AVE S103 (8 cars): 80 DOFs, 32 wheels.

Conventions
-----------
* Vertical displacements and forces are **positive down**; the x axis points in the direction
  of travel ("front" = +x).
* Pitch :math:`\theta` (rad) is positive **front end down**: a point of a body at longitudinal
  distance :math:`\xi` ahead of the body's centre moves down by :math:`z + \xi\theta`.
* A wheel's vertical DOF is its own displacement; the primary spring of wheel *i* joins it to
  the bogie point above its axle, :math:`z_b + \xi_i\theta_b`, :math:`\xi_i = \pm a/2`
  (a = wheelbase).  The secondary spring of bogie *j* joins the bogie centre to the body point
  :math:`z_c + \xi_j\theta_c`, :math:`\xi_j = \pm d/2` (d = bogie centre distance).
* **"1/2" = one rail side.**  Every mass and pitch inertia of a full-width body is halved
  (wheel = wheelset/2, bogie = bogie/2, body = body/2); the per-side suspension is one axle box
  per wheel (k₁, c₁ per axle box, *not* halved) and one air spring per bogie (k₂, c₂ per air
  spring, *not* halved) — equivalently, the full-width suspension stiffness of an axle (two
  boxes) or of a bogie (two air springs) is halved.  The 1/4 bogie is one wheel's share:
  wheel = wheelset/2, sprung mass = bogie/4, carried load = body weight/8.
* Gravity :math:`g` = :data:`GRAVITY_M_S2` = 9.81 m/s² (the paper's 83.4 kN = 8 500 kg × 9.81).

Statics
-------
With the wheel displacements :math:`u_w` prescribed, the other DOFs :math:`u_f` solve
:math:`K_{ff}u_f = g_f - K_{fw}u_w` and the contact forces (upward on the wheels, positive in
compression) are :math:`P = g_w - K_{wf}u_f - K_{ww}u_w`.  Every model is statically determinate
on its wheels (a body on two supports), so :math:`P` equals ``static_wheel_loads_n`` whatever
:math:`u_w` is; :func:`static_state` computes it and the tests hold it.

Modules
-------
:mod:`.model` (the product, :class:`VehicleModel`, and the model names), :mod:`.preset` (the
preset schema: the data a preset YAML holds, validated), :mod:`.builders` (one builder per
model), :mod:`.config` (the ``vehicle:`` section and :func:`build_vehicle`, the one entry
point), :mod:`.statics` (static pose) and :mod:`.modal` (eigenfrequencies).  May import numpy,
scipy, the standard library and the rest of :mod:`track_twin.core`; the presets' YAML files are
read outside the core (:mod:`track_twin.scenario.presets`).
"""

from .builders import half_bogie, half_vehicle, moving_force, moving_mass, quarter_bogie, train, train_axle_positions
from .config import VehicleConfig, build_vehicle
from .modal import Modes, modes
from .model import BUILTIN_PRESETS, GRAVITY_M_S2, MODEL_NAMES, SHORTHANDS, VehicleModel, vehicle_names
from .preset import BogieData, CarData, QuarterBogieData, SecondaryData, VehiclePreset
from .statics import StaticState, static_state

__all__ = [
    "GRAVITY_M_S2",
    "MODEL_NAMES",
    "BUILTIN_PRESETS",
    "SHORTHANDS",
    "VehicleModel",
    "VehicleConfig",
    "VehiclePreset",
    "QuarterBogieData",
    "BogieData",
    "SecondaryData",
    "CarData",
    "StaticState",
    "Modes",
    "vehicle_names",
    "build_vehicle",
    "moving_force",
    "moving_mass",
    "quarter_bogie",
    "half_bogie",
    "half_vehicle",
    "train",
    "train_axle_positions",
    "static_state",
    "modes",
]
