"""``fused`` mode: the paper's observer chain and the observers that close its gaps, in order.

Base: ``paper.Chain`` (wheel forces eqs. (9)-(11), lateral forces eq. (12), roll eq. (14),
velocities eqs. (16)-(19)) with its gains in ``fused.base``.  Each addition is an observer
module of estimator.observers with its equations, units and reasons in its docstring; this
module builds them and sets their order.  Per step:

  0. ``calibration``: the inputs the chain reads are the facade's corrected by the learnt
     self-calibration (wheel speeds times each radius scale, the biases off a_x, a_y, r);
  1. steering cos/sin, wheel forces, slips, lateral forces of the paper chain;
  2. ``pitch``: f_x, the accelerometer's a_x without the body pitch, for every use of a_x;
  3. ``friction_bound``: eq. (12)'s F_y bounded by the Dugoff tire and the friction circle at
     mu_max, and the friction use it claimed;
  4. body forces, eqs. (2)-(3), roll eq. (14), and ``road_bank``'s gyro bank rate (from the
     last step's grade and bank);
  5. velocities, eq. (16) (the first, Lie-split, Euler step on v_x, v_y, r_hat);
  6. ``wheel_speed``: the slip-corrected wheel-speed residual and its gates;
  7. ``grade_loop``: rollback, v_x correction and grade (the second Euler step);
  8. ``friction_fade``: v_y by the kinematics where the friction use is high;
  9. ``road_bank``: bank integral and rate, v_y -= dt g sin(bank);
 10. ``kinematic_vy``: v_y -> l_R r at small lateral specific force;
 11. ``standstill``: zero-velocity update, road angles at rest;
 12. ``rolling_resistance``: the F_x offset learnt; ``grade_loop`` remembers the grade;
 13. ``axle_forces``, ``estimate_outputs`` and ``locked_wheels``: the outputs (the F_x of
     wheels that do not turn from the force sum);
 14. ``friction_estimate``: friction use and peak mu per wheel from those outputs;
 15. ``calibration_radius``, ``calibration_longitudinal``, ``calibration_lateral``,
     ``calibration_cornering``: the self-calibration learns from this step (section
     ``fused.calibration``; docs/calibration.md).  Its mass scales eqs. (2)-(3)'s accelerations,
     the roll moment of eq. (14) and the rolling-resistance offset, its cornering scale
     C_alpha before eq. (12).
docs/accuracy.md has what each observer does to the benchmark's figures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from estimator.jit import bind
from estimator.observers import (
    axle_forces,
    calibration,
    calibration_cornering,
    calibration_lateral,
    calibration_longitudinal,
    calibration_radius,
    estimate_outputs,
    friction_bound,
    friction_estimate,
    friction_fade,
    grade_loop,
    kinematic_vy,
    locked_wheels,
    road_bank,
    rolling_resistance,
    standstill,
    wheel_speed,
)
from estimator.observers.calibration_gains import CalibrationGains, parse_calibration_gains
from estimator.observers.pitch import pitch_compensated
from estimator.variants import paper
from estimator.vehicle_config import VehicleParams
from estimator.yamlfile import Section


@dataclass(frozen=True)
class Gains:
    base: paper.ChainGains  # the paper chain's gains (section ``fused.base``)
    k_v: float             # 1/s, wheel-speed residual into v_x
    k_grade: float         # 1/s^2, wheel-speed residual into g sin(grade)
    k_rate: float          # 1/s^3, wheel-speed residual into d(g sin(grade))/dt (0: no rate)
    k_bank: float          # 1/s, lateral sliding term into g sin(bank)
    slip_tol: float        # m/s, slip the linear correction may miss for a wheel to be used
    mu_ref: float          # -, friction coefficient for the friction use
    mu_max: float          # -, friction coefficient of the bound on eq. (12)
    rest_time: float       # s, relaxation of the road angles to their static values at rest
    gate_speed: float      # m/s, residual gate of a wheel
    gate_ratio: float      # -, residual gate relative to |v_x|
    gate_accel: float      # m/s^2, wheel-acceleration gate (spin or lock onset)
    use_start: float       # -, claimed friction use at which the fade starts
    use_full: float        # -, ... and at which v_y is the kinematics alone
    bank_hold: float       # s, bank loop held this long after the limit
    friction: friction_estimate.FrictionGains  # section ``fused.friction``
    calibration: CalibrationGains  # section ``fused.calibration``


def _grade_poles(ws: Section, dt: float) -> tuple[float, float, float]:
    poles = ws.items("grade_poles")
    if len(poles) not in (2, 3) or not all(isinstance(p, (int, float)) and not isinstance(p, bool)
                                           and p < 0 for p in poles):
        raise ws.error("grade_poles", "must be two or three negative real poles, 1/s")
    poles = tuple(float(p) for p in poles)
    boost = grade_loop.BOOST
    for p in poles:                              # Euler: |1 + p dt| < 1, boosted too
        if abs(1.0 + boost * p * dt) >= 1.0:
            raise ws.error("grade_poles", f"pole {p:g} 1/s (x{boost:g} for "
                           f"{grade_loop.BOOST_TIME:g} s after a start) is unstable under "
                           f"Euler at dt={dt:g}")
    return grade_loop.loop_coefficients(poles)


def parse_gains(section: Section, vehicle: VehicleParams, dt: float) -> Gains:
    """Read the ``fused:`` section; the added loops are checked for Euler stability at ``dt``."""
    base_section = section.section("base")
    base = paper.parse_chain_gains(base_section, vehicle, dt)
    base_section.done()
    ws = section.section("wheel_speed")
    k_v, k_grade, k_rate = _grade_poles(ws, dt)
    wheel_keys = dict(slip_tol=ws.positive("slip_tol", unit="m/s"),
                      mu_ref=ws.number("mu_ref", lo=0.05, hi=1.5),
                      gate_speed=ws.positive("gate_speed", unit="m/s"),
                      gate_ratio=ws.number("gate_ratio", lo=0.0, hi=1.0),
                      gate_accel=ws.positive("gate_accel", unit="m/s^2"))
    ws.done()
    road = section.section("road")
    k_bank = road.positive("k_bank", unit="1/s")
    mu_max = road.number("mu_max", lo=0.1, hi=2.0)
    rest_time = road.number("rest_time", lo=dt, hi=100.0, unit="s")
    road.done()
    lim = section.section("limit")
    use_start = lim.number("use_start", lo=0.0, lo_open=True, hi=5.0)
    use_full = lim.number("use_full", lo=0.0, lo_open=True, hi=5.0)
    if use_full <= use_start:
        raise lim.error("use_full", f"must be above use_start ({use_start:g})")
    bank_hold = lim.number("bank_hold", lo=dt, hi=100.0, unit="s")
    lim.done()
    friction = friction_estimate.parse_friction_gains(section.section("friction"), dt)
    calib = parse_calibration_gains(section.section("calibration"), dt)
    section.done()
    # bank loop: with the lateral gain k_y = l_y + rho_y/eta_y near e = 0 the integral adds the
    # pole -k_bank*k_y...; bounded by the same Euler condition on k_bank*k_y.
    k_y = base.velocity.l_y + base.velocity.rho_y / base.velocity.eta_y
    if k_bank * k_y * dt >= 1.0:
        raise road.error("k_bank", f"k_bank*(l_y + rho_y/eta_y)*dt = {k_bank * k_y * dt:.3g} "
                         "must be < 1")
    return Gains(base=base, k_v=k_v, k_grade=k_grade, k_rate=k_rate, k_bank=k_bank,
                 mu_max=mu_max, rest_time=rest_time, use_start=use_start, use_full=use_full,
                 bank_hold=bank_hold, friction=friction, calibration=calib, **wheel_keys)


class Variant(paper.Chain):
    """The paper chain and the observers of the module doc, for n vehicles.  Wheel-major like
    estimator.variants.paper: per-wheel arrays are (4, n).  Each observer is an attribute with
    its ``state`` (observers.block.Block) and ``params`` (a record).  ``gains`` are the
    chain's (:class:`paper.ChainGains`, section ``fused.base``) as in every variant's
    ``self.gains``; ``fused_gains`` the whole :class:`Gains` of section ``fused``."""

    def __init__(self, vehicle: VehicleParams, gains: Gains, n: int, dt: float, inputs,
                 outputs) -> None:
        from estimator.facade import INPUTS, Buffer

        # The chain reads the inputs as corrected by the learnt calibration (step 0).
        self.measured = inputs
        super().__init__(vehicle, gains.base, n, dt, Buffer(n, INPUTS), outputs)
        self.fused_gains = gains
        g = gains
        cg = g.calibration
        self.calibration = calibration.SelfCalibration(n, cg.enabled)
        """The learnt values (observers.calibration): persist across :meth:`reset`."""
        self.radius_learner = calibration_radius.RadiusLearner(cg.radius, vehicle, n, dt)
        self.longitudinal_learner = calibration_longitudinal.LongitudinalLearner(
            cg.longitudinal, vehicle.rolling_resistance, n, dt)
        self.lateral_learner = calibration_lateral.LateralLearner(cg.lateral, n, dt)
        self.cornering_learner = calibration_cornering.CorneringLearner(cg.cornering, vehicle,
                                                                        n, dt)
        self._c_alpha_nominal = np.array(self.stiffness.c_alpha)
        self._roll_ay = np.zeros(n)
        self._fx_lateral = np.zeros((4, n))
        """F_x (4, n), N, that eq. (12) and the friction bound read (_pre_lateral_calls)."""
        m, c = inputs, self.inputs
        self._correct = (
            bind(np.copyto, c.rows, m.rows),
            bind(calibration.correct_inputs, self.calibration.values.rows, m.wheel_speed.T,
                 m.ax, m.ay, m.yaw_rate, c.wheel_speed.T, c.ax, c.ay, c.yaw_rate),
        )
        self.friction = friction_bound.FrictionBound(vehicle, g.mu_max, n)
        self.wheel_speed = wheel_speed.WheelSpeedResidual(
            vehicle, n, dt, g.mu_ref, g.slip_tol, g.gate_speed, g.gate_ratio,
            g.gate_accel)
        self.grade = grade_loop.GradeLoop(g.k_v, g.k_grade, g.k_rate, n, dt)
        self.fade = friction_fade.FrictionFade(g.use_start, g.use_full, g.bank_hold, n, dt)
        self.bank = road_bank.RoadBank(g.k_bank, self.roll.model, n, dt)
        self.kinematic_vy_params = kinematic_vy.kinematic_vy_params(vehicle.l_rear, dt)
        """kinematic_vy has no state, only this record."""
        self.standstill = standstill.Standstill(g.rest_time, n, dt)
        self.rolling_resistance = rolling_resistance.RollingResistance(vehicle, n, dt)
        self.axle = axle_forces.AxleForces(vehicle, n, dt)
        self.locked_wheels = locked_wheels.LockedWheels(vehicle, n, dt)
        # The vehicle file's stiffnesses at nominal load: the ratio r of the friction
        # estimate's window is calibrated on them (observers.friction_estimate).
        self.friction_estimate = friction_estimate.FrictionEstimate(
            self.lateral.c_sigma, self.lateral.c_alpha, g.friction, g.mu_max, n, dt)
        self.f_x = np.zeros(n)
        """a_x without the body pitch (observers.pitch), m/s^2."""
        self._additions = (self.friction, self.wheel_speed, self.grade, self.fade, self.bank,
                           self.standstill, self.rolling_resistance, self.axle,
                           self.locked_wheels,
                           self.friction_estimate, self.radius_learner,
                           self.longitudinal_learner, self.lateral_learner,
                           self.cornering_learner)
        self._sequence = None
        """The bound calls after step 0 (:meth:`_build_sequence`), built at the first step."""

    def reset(self) -> None:
        self._reset_chain()
        for obs in self._additions:
            obs.reset()

    def reset_vehicles(self, mask: np.ndarray) -> None:
        """Restart the vehicles where ``mask`` (n,) is True (facade's rare path; allocates)."""
        self._reset_chain_vehicles(mask)
        for obs in (self.friction, self.grade, self.fade, self.standstill,
                    self.rolling_resistance, self.axle, self.locked_wheels,
                    self.friction_estimate):
            obs.reset_vehicles(mask)
        for learner in (self.radius_learner, self.longitudinal_learner, self.lateral_learner,
                        self.cornering_learner):
            learner.reset(mask)
        self.wheel_speed.reset_vehicles(mask, self._omega)
        self.bank.reset_vehicles(mask, self.inputs.ay)

    def _prime(self) -> None:
        """First step: the chain's start (paper.Chain._prime), no wheel acceleration, the
        suspension at rest; the call sequence is built (``input_fresh`` is set by then)."""
        self.wheel_speed.start(self._omega)
        self.bank.start(self.inputs.ay)
        super()._prime()
        if self._sequence is None:
            self._sequence = self._build_sequence()

    def _build_sequence(self) -> tuple:
        """Bound calls (estimator.jit.bind) in the order of the module doc; every argument is
        an array or record allocated once, so a step is these calls and nothing else."""
        i, o, v, p, fresh = self.inputs, self.outputs, self.velocity, self.vehicle, self.input_fresh
        wheel, lat, roll, base = self.wheel, self.lateral, self.roll, self.gains
        fb, ws, gr, fa = self.friction.state, self.wheel_speed.state, self.grade.state, self.fade
        bk, st, rr, ax = self.bank.state, self.standstill.state, self.rolling_resistance, self.axle
        fe, lw = self.friction_estimate.state, self.locked_wheels
        cal = self.calibration.values
        vel, f_x, u_y, u_r = v.rows, self.f_x, v.sliding_rows[1], v.sliding_rows[2]
        return self._tire_calls() + (
            bind(pitch_compensated, i.ax, p.pitch_gradient, f_x),
            bind(friction_bound.bound_lateral_forces, fb.rows, self.friction.params,
                 self._fx_lateral, lat.force, self._sigma, self._tan_alpha, f_x, i.ay,
                 self.stiffness.c_sigma, self.stiffness.c_alpha),
            bind(calibration.sprung_lateral_accel, cal.rows, i.ay,
                 p.mass / p.sprung_mass, self._roll_ay),
        ) + self._body_calls() + (
            bind(calibration.scale_body_accel, cal.rows, self._accel3),
            bind(road_bank.gyro_bank_rate, bk.rows, self.bank.params, i.roll_rate, i.ay,
                 i.yaw_rate, gr.sin_grade),
            v.bound_step(f_x, i.ay, i.yaw_rate, roll.phi, self._accel3),
            bind(wheel_speed.wheel_residual, ws.rows, self.wheel_speed.params, wheel.force,
                 lat.force, fb.load, self.stiffness.c_sigma, self._omega, vel, i.yaw_rate, f_x,
                 self._cos_d, self._sin_d),
            bind(grade_loop.correct_and_learn, gr.rows, self.grade.params, ws.rows, vel),
            bind(friction_fade.fade_lateral_feedback, fa.state.rows, fa.params, fb.use, u_y,
                 vel),
            bind(road_bank.integrate_bank, bk.rows, self.bank.params, u_y, fa.state.hold,
                 st.rest, vel),
            bind(kinematic_vy.anchor_vy, self.kinematic_vy_params, vel, roll.phi, i.ay,
                 i.yaw_rate),
            bind(standstill.zero_velocity_update, st.rows, self.standstill.params, self._omega,
                 f_x, i.ay, roll.phi, vel, gr.rows, bk.rows),
            bind(rolling_resistance.learn_offset, rr.state.rows, rr.params, self._body, vel,
                 f_x, fb.load, st.wheels_stopped, cal.mass_scale, fresh.wheel_speed,
                 fresh.motor_torque, fresh.brake_pressure, fresh.ax),
            bind(grade_loop.remember, gr.rows),
            bind(axle_forces.axle_scales, ax.state.rows, ax.params, wheel.force, lat.force,
                 self._cos_d, self._sin_d, roll.phi, i.ay, u_r, fa.state.hold),
            bind(estimate_outputs.motion_outputs, vel, roll.phi, gr.sin_grade, bk.sin_bank,
                 base.v_min, o.vx, o.vy, o.beta, o.yaw_rate, o.roll, o.grade, o.bank),
            bind(estimate_outputs.force_outputs, wheel.force, lat.force, rr.state.offset,
                 ax.state.rows, st.wheels_stopped, fb.load, i.ay, roll.phi,
                 self._out_fx, self._out_fy),
            bind(locked_wheels.locked_wheel_forces, lw.state.rows, lw.params, self._omega, vel,
                 fb.load, f_x, self._out_fx),
            bind(friction_estimate.estimate_friction, fe.rows, self.friction_estimate.params,
                 self._out_fx, self._out_fy, fb.load, self._sigma, self._tan_alpha, vel,
                 st.wheels_stopped),
            bind(np.copyto, o.friction_use.T, fe.use),
            bind(np.copyto, o.mu_peak.T, fe.mu),
            bind(np.copyto, o.mu_confidence.T, fe.confidence),
        ) + (self._learner_calls() if self.calibration.enabled else ())

    def _pre_lateral_calls(self) -> tuple:
        """Each C_alpha times its axle's learnt cornering_scale (observers.calibration); the
        F_x eq. (12) reads, with the slide's forces of the wheels that do not turn
        (observers.locked_wheels.sliding_fx)."""
        st = self.stiffness
        nominal = st.c_alpha if self.gains.lateral_force.load_dependent else self._c_alpha_nominal
        return (bind(calibration.scale_cornering, self.calibration.values.rows, nominal,
                     st.c_alpha),
                bind(locked_wheels.sliding_fx, self._omega, self.velocity.rows,
                     self._out_fx, self.wheel.force, self._fx_lateral))

    def _lateral_fx(self) -> np.ndarray:
        return self._fx_lateral

    def _learner_calls(self) -> tuple:
        """The self-calibration's learners, last: they read this step's residuals and forces."""
        i, fresh, vel = self.inputs, self.input_fresh, self.velocity.rows
        values, valid = self.calibration.values.rows, self.calibration.valid.rows
        ws, fb, st = self.wheel_speed.state, self.friction.state, self.standstill.state
        rl, ll, al = self.radius_learner, self.longitudinal_learner, self.lateral_learner
        cl = self.cornering_learner
        return (
            bind(calibration_radius.learn_radii, rl.state.rows, rl.params, values, valid,
                 ws.residual, ws.used, vel, self._omega, self.wheel.force,
                 self.stiffness.c_sigma, fb.load, i.yaw_rate, self.f_x, i.ay, fb.use,
                 fresh.wheel_speed, fresh.motor_torque, fresh.ax),
            bind(calibration_longitudinal.learn_mass_and_bias, ll.state.rows, ll.params, values,
                 valid, self._accel3, self.f_x, vel, self._brake, ws.used, fb.use,
                 st.wheels_stopped, fresh.wheel_speed, fresh.motor_torque, fresh.brake_pressure,
                 fresh.ax),
            bind(calibration_lateral.learn_lateral_biases, al.state.rows, al.params, values,
                 valid, i.yaw_rate, self.bank.state.sin_bank, vel, st.rest, self.fade.state.hold,
                 fresh.yaw_rate, fresh.ay),
            bind(calibration_cornering.learn_cornering, cl.state.rows, cl.params, values, valid,
                 self._body, i.yaw_rate, i.ay, self.roll.phi, i.steering_wheel_angle, vel,
                 fb.use, fresh.yaw_rate, fresh.ay, fresh.wheel_speed,
                 fresh.steering_wheel_angle),
        )

    def primed_calls(self) -> tuple | None:
        """The bound calls of a step once primed (paper.Chain.primed), in order: step 0 and
        the chain (the facade compiles them with its own, estimator.step_program); None
        before the first step has built them."""
        return None if self._sequence is None else self._correct + self._sequence

    def step(self) -> None:
        for call in self._correct:
            call()
        if not self._primed:
            self._prime()
        for call in self._sequence:
            call()
