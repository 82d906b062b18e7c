"""The catalogue of the estimator's signals: every input and output, once.

Everything that lists inputs or outputs derives from the two tables here: the facade's buffers
(:mod:`estimator.facade`), the CAN mapping's input names and stale bits
(:mod:`estimator.canbus.mapping`), the output DBC's estimate and flag signals, the estimates
table of a run (:mod:`estimator.service.estimates`) and the docs' tables.  Adding an input is
its entry here, its signal in the car's DBC mapping and the variant that reads it.

Names:
  * ``name`` is the facade attribute (``est.inputs.<name>``, ``est.outputs.<name>``) and the
    stem of every derived name: mapping keys ``<name>`` or ``<name>_fl .. _rr`` for per-wheel
    signals, estimate columns ``<name>`` or ``<name>_fl .. _rr``, flags ``valid_<name>``;
  * ``dbc`` is the CamelCase stem in ``dbc/estimator.dbc``: the stale bit of an input is
    ``Stale_<dbc>`` (``Stale_<dbc>_FL ..`` per wheel), an output's value signal ``<dbc>``
    (``<dbc>_FL ..``) and its status bits ``Valid_<dbc>`` and ``Saturated_<dbc>``.

Units are SI (conventions: ISO 8855 axes, wheels FL, FR, RL, RR).
"""

from __future__ import annotations

from dataclasses import dataclass

from estimator.conventions import WHEELS

# Physical quantities of the inputs; the CAN edge converts a DBC unit only to its own quantity
# (estimator.canbus.units).
ANGULAR_SPEED = "angular speed"
ANGLE = "angle"
ACCELERATION = "acceleration"
TORQUE = "torque"
PRESSURE = "pressure"
SPEED = "speed"
WHEEL_SPEED = "wheel speed"
"""A wheel's angular speed (rad/s), given on the bus either as an angular or a linear speed."""


@dataclass(frozen=True)
class Input:
    """One estimator input: ``width`` 1 is (n,) per vehicle, 4 is (n, 4) in wheel order."""

    name: str
    width: int
    unit: str          # SI unit of the facade array
    quantity: str      # what the CAN edge converts it from (one of the quantities above)
    required: bool     # False: reads 0 where the car's mapping does not carry it
    dbc: str           # CamelCase stem of its stale bit in dbc/estimator.dbc
    doc: str


@dataclass(frozen=True)
class Output:
    """One estimate: ``depends`` are the inputs it needs fresh to be valid; ``without`` the
    optional ones among them that ``fused`` estimates it without (where the car does not
    have them: they read 0), by :data:`WITHOUT_RULE`."""

    name: str
    width: int
    unit: str
    dbc: str           # CamelCase stem of its signals in dbc/estimator.dbc
    depends: tuple[str, ...]
    doc: str
    without: tuple[str, ...] = ()


INPUTS: tuple[Input, ...] = (
    Input("wheel_speed", 4, "rad/s", WHEEL_SPEED, True, "WheelSpeed",
          "wheel angular speed, positive rolling forward"),
    Input("motor_torque", 4, "N*m", TORQUE, False, "MotorTorque",
          "inverter torque at the wheel, positive driving forward (0 where not mapped)"),
    Input("brake_pressure", 4, "Pa", PRESSURE, False, "BrakePressure",
          "friction-brake caliper pressure (0 where not mapped)"),
    Input("ax", 1, "m/s^2", ACCELERATION, True, "Ax",
          "longitudinal specific force (body-fixed accelerometer)"),
    Input("ay", 1, "m/s^2", ACCELERATION, True, "Ay",
          "lateral specific force (body-fixed accelerometer)"),
    Input("yaw_rate", 1, "rad/s", ANGULAR_SPEED, True, "YawRate",
          "yaw rate gyro, positive turning left"),
    Input("roll_rate", 1, "rad/s", ANGULAR_SPEED, False, "RollRate",
          "roll rate gyro, positive rolling left side up (0 where not mapped)"),
    Input("steering_wheel_angle", 1, "rad", ANGLE, True, "SteeringWheelAngle",
          "steering-wheel angle, positive steering left (road wheel = this / steering_ratio)"),
)
"""Every input, in buffer order (and the order of the stale-input bits)."""

_ALL = tuple(i.name for i in INPUTS)

WITHOUT_RULE = ("an output does without an optional input when leaving it out (reading 0) "
                "makes none of its RMS errors on the accuracy bench's quick manoeuvres, on any "
                "reference vehicle, worse by more than 25 % of the full set's figure plus a "
                "floor (0.01 m/s, 0.02 deg, 0.02 deg/s, 20 N): estimator bench sensors "
                "--vehicle all --quick, docs/accuracy.md")
"""How ``Output.without`` was chosen (mode ``fused``)."""

OUTPUTS: tuple[Output, ...] = (
    Output("vx", 1, "m/s", "Vx", _ALL, "longitudinal velocity of the CoG",
           without=("roll_rate",)),
    Output("vy", 1, "m/s", "Vy", _ALL, "lateral velocity of the CoG",
           without=("brake_pressure",)),
    Output("beta", 1, "rad", "Beta", _ALL, "sideslip angle atan(v_y / v_x)",
           without=("brake_pressure",)),
    Output("yaw_rate", 1, "rad/s", "YawRate", _ALL, "yaw rate, positive turning left",
           without=("brake_pressure",)),
    Output("roll", 1, "rad", "Roll", ("roll_rate", "ay"),
           "body roll angle relative to the road, positive left side up"),
    Output("grade", 1, "rad", "Grade", _ALL, "road grade, positive nose up",
           without=("brake_pressure",)),
    Output("bank", 1, "rad", "Bank", _ALL, "road bank, positive left side up",
           without=("brake_pressure", "motor_torque")),
    Output("fx", 4, "N", "Fx", ("wheel_speed", "motor_torque", "brake_pressure"),
           "longitudinal tire force in each wheel's frame"),
    Output("fy", 4, "N", "Fy", _ALL, "lateral tire force in each wheel's frame",
           without=("brake_pressure",)),
    Output("friction_use", 4, "-", "FrictionUse", _ALL,
           "friction use |(F_x, F_y)| / F_z of each wheel (eq. (6) load; fused mode, else 0)"),
    Output("mu_peak", 4, "-", "MuPeak", _ALL,
           "peak friction coefficient under each wheel, the last estimate (fused mode: "
           "observers.friction_estimate); use it where mu_confidence > 0"),
    Output("mu_confidence", 4, "-", "MuConfidence", _ALL,
           "confidence of mu_peak, 0..1; 0 while the excitation allows no estimate (and in "
           "modes without one)"),
)
"""Every estimate, in buffer order.  ``depends`` is the paper's chain (Figure 3): the roll
observer reads only the roll rate and a_y, the wheel observer only wheel speeds and torques;
F_y needs the slips (velocities, steering, yaw rate), and the velocity observer closes the loop
over all.  A variant may declare other dependencies (its module's ``DEPENDS``)."""

REJECT_REASONS: tuple[str, ...] = ("length", "checksum", "counter", "range", "nonfinite",
                                   "decode", "qualifier", "direction")
"""Why the CAN edge rejects an input frame or signal, in the order status lines list them
(each is explained in :mod:`estimator.canbus.decoder`)."""


def layout(entries) -> tuple[tuple[str, int], ...]:
    """(name, width) of ``entries`` in order: the layout of a facade Buffer."""
    return tuple((e.name, e.width) for e in entries)


def per_wheel(stem: str, sep: str = "_", upper: bool = False) -> tuple[str, ...]:
    """``stem`` with each wheel suffix, in wheel order (``fx`` -> ``fx_fl .. fx_rr``)."""
    return tuple(f"{stem}{sep}{w.upper() if upper else w}" for w in WHEELS)


def columns(entries) -> tuple[str, ...]:
    """Scalar column names of ``entries``: ``name``, or ``name_fl .. name_rr`` per wheel."""
    out: list[str] = []
    for e in entries:
        out.extend((e.name,) if e.width == 1 else per_wheel(e.name))
    return tuple(out)


DEPENDS: dict[str, tuple[str, ...]] = {o.name: o.depends for o in OUTPUTS}
"""Output name -> the inputs it depends on (the default of every variant)."""


def needs(mode: str, depends: dict[str, tuple[str, ...]] | None = None,
          ) -> dict[str, tuple[str, ...]]:
    """Output name -> the inputs it cannot be estimated without in ``mode``: its dependencies
    (``depends``, default :data:`DEPENDS`; a variant's own ``DEPENDS``) less, for ``fused``,
    its ``without`` (the other modes were not measured: they need every dependency)."""
    depends = DEPENDS if depends is None else depends
    return {o.name: tuple(i for i in depends[o.name]
                          if not (mode == "fused" and i in o.without)) for o in OUTPUTS}


def available(mapped, mode: str, depends: dict[str, tuple[str, ...]] | None = None,
              ) -> dict[str, bool]:
    """Output name -> whether it can be estimated with the inputs ``mapped`` (names of
    :data:`INPUTS`) in ``mode``: everything it :func:`needs` is mapped.  An output that cannot
    is flagged invalid at every step (the facade's ``absent``)."""
    mapped = set(mapped)
    return {out: set(need) <= mapped for out, need in needs(mode, depends).items()}


def mapping_keys(entry: Input) -> tuple[str, ...]:
    """The mapping keys of an input: ``name``, or ``name_fl .. name_rr`` per wheel."""
    return (entry.name,) if entry.width == 1 else per_wheel(entry.name)


def absent_inputs(mapped_keys) -> tuple[str, ...]:
    """Inputs not fully carried by a mapping whose keys are ``mapped_keys`` (a per-wheel input
    with any wheel unmapped is absent: its other wheels read 0)."""
    keys = set(mapped_keys)
    return tuple(i.name for i in INPUTS if not set(mapping_keys(i)) <= keys)
