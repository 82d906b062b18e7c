"""``fused`` mode: the paper's observer chain plus what the accuracy benchmark shows is missing.

Base: the ``paper`` chain (the observer classes of estimator.observers in the order of
estimator.variants.paper: wheel forces eqs. (9)-(11), lateral forces eq. (12), roll eq. (14),
velocities eqs. (16)-(19); its observers, constants and arrays are ``paper.Chain``, which this
Variant extends) with its gains in ``fused.base``.  Added inside the chain:

0. Friction bound on eq. (12), two parts.  (a) The Dugoff tire at mu_max, eqs. (4)-(5):
   |F_y,i| <= |C_alpha tan(alpha_i)| g(sigma_i, alpha_i, F_z,i, mu_max) (model.dugoff.dugoff_g,
   F_z from eq. (6)).  A coasting wheel's held Dugoff factor relaxes to 1, the linear tire,
   which near the friction limit claims up to 3.4 mu_max F_z (paper_sudden_steer); Dugoff's own
   curve at mu_max = 1 fits the plant's tires there (a common mu of 1.01-1.05
   reproduces both axles' forces of that run at its true slip angles; 0.51 those of the slalom,
   mu 0.45).  A driven wheel's factor, learnt from its F_x, is lower than the bound where the
   road is below mu_max, so the bound does not act there.  Measured (with addition 12 at
   use_start/use_full 0.6/1.0): paper_sudden_steer v_y 0.178 -> 0.154 m/s, yaw rate 0.178 ->
   0.114 deg/s, F_y 195 -> 131 N; with the limit at 0.7/1.1 (addition 12) see there.
   (b) |F_y| <= sqrt((mu_max F_z)^2 - F_x^2).  Eq. (12) divides by the slip; at a locked or
   spinning wheel, or while F_x and sigma disagree in sign (held Dugoff factor over a small
   1 + sigma), it returns forces no tire can carry and the lateral loop of eq. (16) diverges
   (measured on braking_downhill, docs/accuracy.md).

Then, as a second (Lie-split) Euler step on the same velocity state, the additions below.  Each
closes an observability gap of eq. (16) that the notes describe and docs/accuracy.md measures:

1. Slip-corrected wheel speeds as a v_x measurement.  Eq. (16) corrects v_x only through drag
   and cornering slip, so on a grade or with an accelerometer bias it drifts.  Per wheel, the
   slip that the estimated force implies (Dugoff eq. (4) in its linear range, f(lambda) = 1:
   F_x = C_sigma sigma/(1 + sigma), so R*omega/(1 + sigma) = R*omega*(1 - F_x/C_sigma)) gives the
   wheel-centre speed, projected to the CoG as in notes item 6:
       v_x,i = (R omega_i (1 - F_xi/C_sigma,i) - (v_y + r x_i) sin d_i) / cos d_i + r y_i.
   A wheel is used only while the slip that this linear correction may miss is small: Dugoff's
   f(lambda) is a function of the friction use u_i = |F_i|/(mu_ref F_zi) alone (eqs. (4)-(5):
   |F| = (1 - lambda/2) mu F_z for lambda < 1, so f = 4u(1 - u) above u = 1/2, 1 below;
   model.dugoff.dugoff_f_of_use; F_z from eq. (6)), and the slip the tire needs for its F_x
   is 1/f times the linear one, so the wheel is used while
       R |omega_i| |F_xi|/C_sigma,i (1/f_i - 1) < ``slip_tol``   (and u_i < 1),
   its residual is within ``gate_speed + gate_ratio*|v_x|`` and its acceleration
   R domega/dt within ``gate_accel`` of a_x + r v_y (wheel spin or lock beyond the tire model).
   Until 15 Dec the first test was u_i < 0.6: in paper_sudden_steer's limit cornering that
   left no wheel while the outer wheels, at u 0.8-0.9 but coasting (F_x 220 N), read v_x to
   0.03-0.05 m/s (their true slip 4-5e-3, the linear one 3e-3), and the grade was held at
   3.5 deg while the road's fell from 3.1 to 0.9 deg; the inner wheels (u ~1, slip 15-21e-3
   against 3.5e-3 linear) stay out.  A braking front wheel at u = 0.7 (F_x 3300 N, linear slip
   speed 0.83 m/s at 20 m/s) misses 0.16 m/s and stays out too.  Measured (seed 0, the poles
   then -1.5/-2/-0.5, slip_tol 0.05 m/s): paper_sudden_steer grade RMS 0.83 -> 0.64 deg, bank
   0.62 -> 0.53 deg, v_x 0.043 -> 0.025 m/s, v_y 0.070 -> 0.058 m/s; the other runs within
   0.01.  Dugoff's 1/f also as a correction of the slip (not only as its uncertainty) was
   tried: v_y 0.064 m/s, grade 0.645 deg, not kept.  GATE_GROWTH widens the residual gate
   (widening ``unused``) to catch v_x again after it left the wheels; before 15 Dec it needed
   all four wheels to agree, which a split-mu stop with two locked wheels never gives, and it
   fell back to zero the step a wheel came in, so the gate closed again before v_x had
   converged (docs/accuracy.md).  The residual gate was 0.5 m/s + 5 %; a wheel slowly locking
   (split-mu, or a tire on a road below mu_ref) reads up to 1 m/s low inside it and pulled
   v_x: at 0.35 m/s + 2 % the split_mu_braking 95th percentile of v_x over 96 perturbed
   vehicles went 0.92 -> 0.54 m/s (with addition 15; 0.53 before the new gate of 15 Dec).
   The mean residual eps of the used wheels drives
       v_x += dt*(k_v*eps - g*sin(theta_hat)),    g*sin(theta_hat) += dt*(q - k_grade*eps),
       q += -dt*k_rate*eps   (q: the grade's rate of change, d(g sin(theta))/dt)
   a third-order loop s^3 + k_v s^2 + k_grade s + k_rate (three ``grade_poles``; with two, q = 0
   and the loop is s^2 + k_v s + k_grade).  The third pole removes the lag of a two-pole loop
   behind a grade that changes steadily (rate x k_v/k_grade, about 1.2 s of grade change with
   poles -1.5/-2): paper_slalom grade RMS 0.65 -> 0.46 deg, paper_sudden_steer 1.23 -> 1.04 deg,
   v_x 0.035 -> 0.022 and 0.053 -> 0.032 m/s; the price is at the slip onsets that addition 10
   rolls back: braking_downhill grade 0.30 -> 0.41 deg, ice_acceleration 0.11 -> 0.18 deg and
   v_x 0.037 -> 0.043 m/s (all inside their targets).  Since 15 Dec the poles are -2/-2.5/-1:
   addition 15 removed what kept them slower (braking_downhill's stop); seed 0 sudden-steer
   grade 0.64 -> 0.40 deg, bank 0.53 -> 0.41, slalom grade 0.46 -> 0.28 deg, ice_acceleration
   v_x 0.042 -> 0.057 m/s (docs/accuracy.md, item 11).  q is bounded by RATE_MAX, is zero at rest
   and without a usable wheel (a rate must not be extrapolated while the wheels slip).  With no
   usable wheel the correction is off and v_x integrates a_x with the last grade (as an ESC
   does while slipping).
2. Road grade from that loop: the integral term is g*sin(theta_r) ("grade from a_x minus
   dv_x/dt", but through the observer instead of a differentiated speed).  The paper's
   reconstruction from u_x (observers.road_angles) cannot work: grade is absent from
   a_x - F_x/m (notes); u_x keeps its job of rejecting accelerometer bias and noise.
3. Road bank by integral action on the lateral sliding term (and its rate from the roll gyro,
   addition 14).  In eq. (16) v_y' lacks the
   -g sin(phi_r) of the kinematics (conventions), so on a bank u_y must carry it and e_y stays
   off zero, i.e. F_y_hat and v_y are biased.  With
       g*sin(phi_r_hat) += -dt*k_bank*u_y,    v_y += -dt*g*sin(phi_r_hat)
   the steady state has u_y = 0 and the bank in its own state.
4. Standstill (all |omega| < OMEGA_STOP and |a_x| < A_STOP, and |v_x| < V_STOP or so for
   T_STOP): v_x = v_y = 0 (zero-velocity update; eq. (12)'s slips are 0/0 there and the velocity
   loop has nothing to observe), and the road angles relax with ``rest_time`` to their static
   values sin(theta_r) = a_x/g, sin(phi_r) = a_y/g - sin(phi_hat) (specific force at rest).
5. Four stopped wheels (at rest or locked in a slide): F_x and F_y out of eq. (7)/(12) are
   meaningless (unknown static brake torque, 0/0 slips); the outputs are the specific force
   shared by the eq. (6) loads, F_x,i = a_x F_z,i/g, F_y,i = (a_y - g sin(phi_hat)) F_z,i/g.
6. Rolling resistance: eq. (7) has none, so the wheel observer's F_x holds the tire force plus
   the rolling-resistance force; the offset (sum F_x_hat - m a_x - C_x v_x|v_x|)/4, low-passed
   over RR_TIME, is taken off the F_x outputs (an accelerometer bias enters it too).
7. Kinematic anchor of v_y: with |a_y - g sin(phi_hat)| < KIN_ALAT the rear slip angle is ~0,
   so v_y relaxes to l_R r over KIN_TIME (spinning or locked wheels leave eq. (12) without slip
   sensitivity, and v_y would integrate the gyro bias times v_x).
8. Pitch compensation of a_x (before everything above): the accelerometer is fixed to the body,
   which pitches (nose up) by theta_p = k_p f_x under the longitudinal specific force f_x
   (quasi-static suspension, ``pitch_gradient`` k_p of the vehicle file), so it reads
   a_x = f_x + g sin(theta_p) (sim/sensors.py).  The paper takes a_x as the body-frame
   acceleration; uncompensated, the extra g sin(theta_p) (0.28 m/s^2 at 0.9 g braking, 1.8 deg/g)
   is integrated into v_x wherever the wheels cannot be used and pulls the grade estimate.
   Every use of a_x in this mode (eq. (6) loads, eq. (16), the additions) takes f_x instead.
   Measured (docs/accuracy.md): braking_downhill v_x RMS 0.62 -> 0.26 m/s, ice_acceleration
   0.125 -> 0.052 m/s, split_mu_braking grade 0.35 -> 0.05 deg, standstill_banked grade
   0.25 -> 0.09 deg; no run worse by more than 0.01 m/s or 0.08 deg.
10. Grade rollback: when the last usable wheel is lost (all four spin up or lock), the grade
   goes back to its value ROLLBACK_TIME (0.25 s) before.  During the slip onset, before the
   gates close, the linear tire model of addition 1 mispredicts the wheel speed and the
   residual pulls the grade integrator (0.24 deg in braking_downhill), which v_x then
   integrates for as long as the wheels slip.  Measured: braking_downhill v_x RMS 0.092 ->
   0.048 m/s, grade 0.40 -> 0.30 deg; ice_acceleration v_x 0.073 -> 0.037 m/s, grade 0.22 ->
   0.11 deg; no other run changes by more than 0.02.
12. Kinematic v_y at the friction limit.  Eq. (12) has no longitudinal slip to work with when
   the wheels coast, its Dugoff factor relaxes to 1 (the linear tire) and the friction bound
   caps it at mu_max; near the limit the real tire's force flattens long before, so the
   front/rear split is wrong (front too high, rear too low) and the lateral loop settles at too
   small a slip angle: in paper_sudden_steer's limit cornering (mu 0.9) v_y was 0.95 m/s off and
   the bank loop took the force error for bank (4.8 deg off).  The friction use that eq. (12)
   claims, max_i |(F_x, F_y)_i| / (mu_max F_z,i) before the bound (addition 0), weighs the
   lateral sliding term out of v_y: w = 0 below ``use_start``, 1 at ``use_full``, linear between,
   and v_y -= dt w u_y after eq. (16), so at the limit v_y integrates the kinematics with the
   bank of addition 14 (as the EKF does by skipping its cornering pseudo-measurement above a
   friction use).  The bank loop is held as long (weight 1 - hold, hold = max(w, hold -
   dt/bank_hold)): when the lateral feedback returns v_y must first converge before u_y means
   bank again.  Measured (with the hard cap of 0(b) alone, limit 0.6/1.0): paper_sudden_steer
   v_y RMS 0.27 -> 0.18 m/s, beta 0.73 -> 0.50 deg, bank 1.39 -> 0.98 deg, grade 1.04 -> 0.83
   deg; no other run changes by more than 0.003.  With the Dugoff bound 0(a) the tire model
   stays right further into the limit and the fade starts later: use_start/use_full 0.7/1.1,
   chosen on 128 perturbed vehicles (mu +-20 %): the medians of 0.6/1.0-0.8/1.2 agree (v_y
   0.165-0.168 m/s) and 0.7/1.1 has the most vehicles inside the v_y and beta targets (31 %,
   36 %; 0.6/1.0 17 %, 24 %); 1.0/1.5 has a tail (95th percentile 0.96 m/s) where the road is
   below mu_max.  Seed 0: v_y 0.114 m/s, beta 0.31 deg.  Re-checked with addition 14 (96
   vehicles): v_y median / 95th percentile 0.069/0.158, 0.063/0.161, 0.082/0.163, 0.126/0.375
   m/s for 0.6/1.0, 0.7/1.1, 0.8/1.2, 1.0/1.5.  While the bank loop is held, addition 14 still
   moves the bank with the roll gyro; no tire model without the road's mu sees v_y at a
   friction use of 0.9-1.0 on all four tires, so the kinematics are all v_y has there.
13. Axle forces from the specific force and the yaw moment.  Where the lateral loop no longer
   closes the force balance (addition 12), and wherever eq. (12)'s front/rear split is off,
   the F_y outputs disagree with what the IMU measures.  Two balances give the axles' lateral
   forces without a tire model (eq. (3), the yaw line of eq. (1)): F_f + F_r = m (a_y -
   g sin(phi)) - sum F_x,i sin(d_i), and l_F F_f - l_R F_r = (l_F A_f - l_R A_r) + J_z u_r,
   where A_f, A_r are eq. (12)'s axle forces (F_y,i cos(d_i) summed) and u_r, the yaw sliding
   term of eq. (16) (low-passed over U_R_TIME), is the yaw moment the model misses (r_hat'
   = M_z_hat/J_z + u_r follows the gyro).  Each axle's F_y outputs are scaled by F_f/A_f,
   F_r/A_r (bounded to [SCALE_MIN, SCALE_MAX]; one common factor if an axle carries under
   FY_MIN), with weight max(hold, |a_y - g sin(phi)|/FY_ALAT) so that straight running keeps
   eq. (12)'s forces.  The left/right share within an axle stays eq. (12)'s.  Measured (before
   the Dugoff bound): paper_sudden_steer F_y RMS 405 -> 195 N (per axle over 6-8 s: 1050 -> 129
   N front, 1074 -> 126 N rear), paper_slalom 215 -> 195 N, banked_turn 132 -> 130 N,
   split_mu_braking 71 -> 75 N.
14. Bank rate from the roll gyro.  The gyro measures the body's absolute roll rate: the
   suspension's roll relative to the road, plus the rate at which the road's bank changes under
   the car, plus the road's turn about the vertical seen in a frame pitched by the grade,
   r tan(theta_r)/cos(phi_r) (sim/sensors.py).  The suspension's part is eq. (13) driven by a_y
   alone (the lateral specific force the body feels, whatever the bank), run open loop here;
   the turn uses the measured r and the grade and bank of the additions; what is left is the
   bank rate, and d sin(bank)/dt = cos(bank) times it is added to the bank state of addition 3
   every step (not at standstill).  The lateral loop's integral action then only removes the
   gyro's bias (a steady error of bias/k_bank), so k_bank drops from 2 to 0.5 1/s and takes in
   much less of eq. (12)'s force error (which in the slalom oscillated the bank by 2 deg), and
   while addition 12 holds the bank loop at the friction limit the bank still follows the road.
   Measured offline on the plant's sensors (before the simulator had the turn term): the
   difference tracks the road's bank rate with 0.13 deg/s RMS error (the gyro's noise is 0.11
   deg/s) against 0.6-0.8 deg/s of bank rate, gain 1.00, correlation 0.98 (the roll observer's
   own residual, which the gyro pulls, reads it at twice its size).  RMS, before (k_bank 2, no
   gyro rate) -> after, on the simulator with the turn term: paper_slalom bank 0.83 -> 0.24 deg,
   v_y 0.081 -> 0.074 m/s; paper_sudden_steer bank 0.75 -> 0.62 deg, v_y 0.108 -> 0.070 m/s,
   beta 0.30 -> 0.19 deg, grade 0.89 -> 0.83 deg; banked_turn bank 0.26 -> 0.09 deg; on the
   straight runs v_y 0.015-0.020 -> 0.001 m/s and bank 0.10-0.14 -> 0.01-0.07 deg (less of the
   yaw-gyro bias times v_x is taken for bank).  Without the turn term the sudden steer's bank
   reads 1.10 deg and v_y 0.245 m/s; with it the bank keeps the grade's error through
   r tan(theta): 2.6 deg of grade held through the limit at r = 0.4 rad/s is 1 deg/s of false
   bank rate.  (On the simulator before it had the turn term, sudden-steer bank 0.12 deg.)
15. When the wheels teach the grade.  The residual of addition 1 corrects v_x whenever a wheel
   is used, but it drives the grade (and its rate q) only (a) above V_GRADE: at the stop the
   locked wheels' residual is the stop transient (braking_downhill pulled the grade 2.5 deg
   off at 6.2 s; seed 0 with the poles below: grade RMS 0.63 -> 0.14 deg, standstill_banked
   0.135 -> 0.028 deg); (b) while the gate of addition 1 is not widened: a re-acquisition's
   residual is v_x's drift while no wheel was usable, not grade (a split-mu stop pulled the
   grade to -8.9 deg at re-acquisition); (c) from two or more wheels: one wheel slowly
   locking or spinning cannot be told from a grade, two that agree can (split_mu_braking over
   96 vehicles: grade 95th percentile 2.0 -> 1.1 deg, v_x 1.14 -> 0.92 m/s); (d) after those
   wheels have been used for SETTLE_TIME: a wheel coming back from spin or lock still carries
   slip the linear correction misses (ice_acceleration seed 0, grade RMS 0.21 -> 0.04 deg).
   Otherwise the grade holds and q is zero.
Outputs: v_x, v_y, beta from the corrected state, grade and bank from 2 and 3, the rest from the
paper chain.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from estimator.conventions import G
from estimator.jit import kernel, maximum, minimum
from estimator.model.dugoff import dugoff_f_of_use, dugoff_g
from estimator.model.forces import body_forces, total_forces
from estimator.model.loads import normal_load, normal_load_coefficients
from estimator.model.slips import slips, steering_cos_sin, wheel_velocities
from estimator.observers.velocity import beta
from estimator.params import VehicleParams
from estimator.variants import paper
from estimator.yamlfile import Section

OMEGA_STOP = 1.0
"""All four |omega| below this (rad/s, 0.3 m/s at the rim; above the sensor noise at rest) ..."""
V_STOP = 1.0
"""... and |v_x| estimated below this, m/s (four locked wheels at speed are a slide) ..."""
A_STOP = 2.0
"""... and |a_x| (low-passed over AX_TIME) below this, m/s^2 (a locked slide decelerates at
mu g; slopes up to 11 deg) ..."""
AX_TIME = 0.3
"""s, low-pass of a_x for the standstill test (the body pitches after stopping)."""
T_STOP = 1.0
"""... and |v_x| < V_STOP or the two above held this long, s: the car is at rest."""
ACCEL_TIME = 0.05
"""s, low-pass of the wheel accelerations for the acceleration gate."""
BOOST, BOOST_TIME = 3.0, 1.0
"""For BOOST_TIME s after a start or reset the grade loop's poles are BOOST times faster (as a
Kalman filter's gain is large while its initial covariance is): the grade starts at 0 and must be
found before the first manoeuvre.  Measured on braking_downhill, which brakes at 1 s on a 6 %
slope (with addition 8, poles -1.5/-2/-0.5 and BOOST 5): v_x RMS 0.26 m/s (3x for 0.6 s) ->
0.092 m/s, grade 0.67 -> 0.40 deg; the price is ice_acceleration, whose spin-up pulls a faster
loop harder: v_x 0.052 -> 0.073 m/s (docs/accuracy.md).  With the faster poles of 15 Dec
(-2/-2.5/-1) 3x gives about the old boosted loop (-6/-7.5/-3 1/s); over 96 perturbed vehicles
(median / 95th percentile) braking_downhill v_x 0.123/0.232 m/s and ice_acceleration
0.052/0.103 m/s, against 0.127/0.242 and 0.055/0.124 at 4x (5x: a noisier grade at the lock,
0.13 deg off on seed 0)."""
KIN_ALAT, KIN_TIME = 0.3, 2.0
"""m/s^2, s: addition 7 (v_y -> l_R r at small lateral specific force, over KIN_TIME)."""
RR_TIME = 5.0
"""s, low-pass of the rolling-resistance offset of the wheel observer's F_x (addition 6)."""
ROLLBACK_TIME = 0.25
"""s, addition 10: how far back the grade goes when the last usable wheel is lost."""
RATE_MAX = 0.05
"""1/s, bound of the grade-rate state (third grade pole): 3 deg/s of grade change."""
FY_ALAT = 4.0
"""m/s^2: addition 13 scales the F_y outputs fully from this lateral specific force up (and at
the friction limit of addition 12), in proportion below."""
U_R_TIME = 0.05
"""s, low-pass of the yaw sliding term u_r before it is read as a yaw-moment error (addition
13; J_z u_r carries the gyro noise times l_r = 100 1/s)."""
FY_MIN = 100.0
"""N: an axle whose eq. (12) force is below this is not rescaled by addition 13."""
SCALE_MIN, SCALE_MAX = 0.3, 3.0
"""Bounds of addition 13's scale factors."""
GATE_GROWTH = 2.0
"""m/s per s without a usable wheel while two or more candidate wheels (rolling, inside the
slip-model and acceleration gates) agree with each other: the residual gate widens so that an
estimate that left the wheels (a misjudged slide) is caught again instead of being locked out
forever; spinning or locking wheels fail the acceleration gate or disagree and do not widen it.
Once a wheel is caught, the widening shrinks at twice this rate (not at once: the gate would
close on the residual before v_x has converged to it)."""
V_GRADE = 1.0
"""m/s: below this |v_x| the wheels still correct v_x but do not teach the grade (addition 15;
at the stop the residual is the tire's stop transient, and at rest addition 4 takes over)."""
SETTLE_TIME = 0.5
"""s: two or more wheels must have been used this long before they teach the grade (addition
15: a wheel coming back from spin or lock still carries slip the linear correction misses)."""


@dataclass(frozen=True)
class Gains:
    base: paper.Gains      # the paper chain's gains (section ``fused.base``, same keys as paper)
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
    use_start: float       # -, claimed friction use at which addition 12 starts
    use_full: float        # -, ... and at which v_y is the kinematics alone
    bank_hold: float       # s, bank loop held this long after the limit


def parse_gains(section: Section, vehicle: VehicleParams, dt: float) -> Gains:
    """Read the ``fused:`` section; the added loops are checked for Euler stability at ``dt``."""
    base = paper.parse_gains(section.section("base"), vehicle, dt)
    ws = section.section("wheel_speed")
    poles = ws.items("grade_poles")
    if len(poles) not in (2, 3) or not all(isinstance(p, (int, float)) and not isinstance(p, bool)
                                           and p < 0 for p in poles):
        raise ws.error("grade_poles", "must be two or three negative real poles, 1/s")
    p1, p2 = float(poles[0]), float(poles[1])
    p3 = float(poles[2]) if len(poles) == 3 else None
    if p3 is None:                               # s^2 + k_v s + k_grade = (s - p1)(s - p2)
        k_v, k_grade, k_rate = -(p1 + p2), p1 * p2, 0.0
    else:                                        # s^3 + k_v s^2 + k_grade s + k_rate
        k_v, k_grade, k_rate = -(p1 + p2 + p3), p1 * p2 + p1 * p3 + p2 * p3, -p1 * p2 * p3
    slip_tol = ws.positive("slip_tol", unit="m/s")
    mu_ref = ws.number("mu_ref", lo=0.05, hi=1.5)
    gate_speed = ws.positive("gate_speed", unit="m/s")
    gate_ratio = ws.number("gate_ratio", lo=0.0, hi=1.0)
    gate_accel = ws.positive("gate_accel", unit="m/s^2")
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
    section.done()
    for p in (p1, p2) if p3 is None else (p1, p2, p3):   # Euler: |1 + p dt| < 1, boosted too
        if abs(1.0 + BOOST * p * dt) >= 1.0:
            raise ws.error("grade_poles", f"pole {p:g} 1/s (x{BOOST:g} for {BOOST_TIME:g} s after "
                           f"a start) is unstable under Euler at dt={dt:g}")
    # bank loop: with the lateral gain k_y = l_y + rho_y/eta_y near e = 0 the integral adds the
    # pole -k_bank*k_y...; bounded by the same Euler condition on k_bank*k_y.
    k_y = base.velocity.l_y + base.velocity.rho_y / base.velocity.eta_y
    if k_bank * k_y * dt >= 1.0:
        raise road.error("k_bank", f"k_bank*(l_y + rho_y/eta_y)*dt = {k_bank * k_y * dt:.3g} "
                         "must be < 1")
    return Gains(base=base, k_v=k_v, k_grade=k_grade, k_rate=k_rate, k_bank=k_bank,
                 slip_tol=slip_tol, mu_ref=mu_ref, mu_max=mu_max, rest_time=rest_time,
                 gate_speed=gate_speed, gate_ratio=gate_ratio, gate_accel=gate_accel,
                 use_start=use_start, use_full=use_full, bank_hold=bank_hold)


@kernel
def _pitch_compensated(ax, pitch_gradient, out):
    """Addition 8: longitudinal specific force in the road frame, m/s^2, from the body-fixed
    accelerometer's a_x, which the quasi-static pitch theta_p = k_p f_x tilts by g sin(theta_p)
    (sim/sensors.py): f_x = a_x - g sin(k_p f_x), solved by two fixed-point steps; the error left
    is (k_p g)^2 ~ 1e-3 of the correction (4e-4 m/s^2 at 12 m/s^2)."""
    for k in range(ax.shape[0]):
        f = ax[k] - G * math.sin(pitch_gradient * ax[k])
        out[k] = ax[k] - G * math.sin(pitch_gradient * f)


@kernel
def _friction_bound(fz, fy, fx, ax, ay, c0, c_ax, c_ay, mu_max, limit, sigma, tan_alpha,
                    c_sigma, c_alpha):
    """Addition 0 in place on ``fy`` (4, n): |F_y| no more than the Dugoff tire gives at mu_max
    (eqs. (4)-(5), with ``sigma``, ``tan_alpha`` and the per-wheel ``c_sigma``, ``c_alpha``), and
    |F_y| <= sqrt((mu_max F_z)^2 - F_x^2), with the eq. (6) loads F_z (>= 0) left in ``fz``;
    ``limit`` (n,) the largest friction use that eq. (12)
    claims before the bound, max_i |(F_x, F_y)_i| / (mu_max F_z,i) (F_z >= 100 N; addition 12)."""
    for k in range(fx.shape[1]):
        limit[k] = 0.0
    for i in range(fx.shape[0]):
        for k in range(fx.shape[1]):
            load = maximum(normal_load(ax[k], ay[k], c0[i], c_ax[i], c_ay[i]), 0.0)
            fz[i, k] = load
            cap = load * mu_max
            # sqrt, not math.hypot: hypot does not vectorise and costs 10x here
            use = math.sqrt(fx[i, k] * fx[i, k] + fy[i, k] * fy[i, k]) / maximum(cap, 100.0)
            limit[k] = maximum(limit[k], use)
            # the Dugoff tire's lateral force at this slip on a road of mu_max, eqs. (4)-(5)
            lat = abs(c_alpha[i] * tan_alpha[i, k] * dugoff_g(sigma[i, k], tan_alpha[i, k],
                                                              load, mu_max, c_sigma[i],
                                                              c_alpha[i]))
            fy[i, k] = maximum(minimum(fy[i, k], lat), -lat)
            cap = math.sqrt(maximum(cap * cap - fx[i, k] * fx[i, k], 0.0))
            fy[i, k] = maximum(minimum(fy[i, k], cap), -cap)


@kernel
def _wheel_residual(eps, used, unused, vxi, fz, omega_prev, domega, fx, fy, omega, vx, vy, r,
                    ax, cos_d, sin_d, xw, yw, inv_cs, radius, dt, inv_mu_ref, slip_tol,
                    gate_ratio, gate_speed, gate_accel, growth):
    """Addition 1 of the module doc: per vehicle, eps = mean over the usable wheels of the
    slip-corrected wheel speed minus v_x (0 if none); ``used`` their number; ``unused`` the
    gate widening, m/s; ``vxi`` (4, n) the residual per wheel; ``fz`` bounded below by 100 N;
    ``omega_prev`` and ``domega`` (low-passed R domega/dt) the acceleration gate's state."""
    for k in range(vx.shape[0]):
        gate = abs(vx[k]) * gate_ratio + gate_speed + unused[k]   # + GATE_GROWTH * time unused
        accel_body = r[k] * vy[k] + ax[k]        # a_x + r v_y: without the grade estimate,
        n_used, total = 0.0, 0.0                 # which must not gate its own correction
        n_cand, hi, lo = 0.0, -math.inf, math.inf
        for i in range(4):
            # slip-corrected wheel-centre speed R omega (1 - F_x/C_sigma), projected to the CoG
            rim = omega[i, k] * radius
            slip_speed = fx[i, k] * inv_cs[i] * rim  # R omega sigma/(1 + sigma), linear tire
            v = rim - slip_speed
            v = (v - (r[k] * xw[i] + vy[k]) * sin_d[i, k]) / cos_d[i, k] + r[k] * yw[i]
            v = v - vx[k]
            vxi[i, k] = v
            load = maximum(fz[i, k], 100.0)
            fz[i, k] = load
            # slip-model gate: the slip the linear correction misses, R omega |F_x|/C_sigma
            # (1/f - 1), with Dugoff's f at the friction use |F|/(mu_ref F_z) (not hypot: slower)
            f = dugoff_f_of_use(math.sqrt(fx[i, k] * fx[i, k] + fy[i, k] * fy[i, k]) / load
                                * inv_mu_ref)
            use = 1.0 if f > 0.0 and abs(slip_speed) * (1.0 - f) < slip_tol * f else 0.0
            # acceleration gate: R domega/dt (low-passed over ACCEL_TIME) against a_x + r v_y
            # (the car's up to g sin(grade): gate_accel covers grades); spin-up or lock departs
            # at once, before its residual leaves the gate, and must not pull the grade
            # integrator meanwhile
            rate = (omega[i, k] - omega_prev[i, k]) * (radius / dt)
            omega_prev[i, k] = omega[i, k]
            d = domega[i, k] + (rate - domega[i, k]) * (dt / ACCEL_TIME)
            domega[i, k] = d
            if abs(d - accel_body) > gate_accel:
                use = 0.0
            if use > 0.5 and abs(omega[i, k]) >= OMEGA_STOP:   # a candidate for the widening
                n_cand += 1.0
                hi, lo = maximum(hi, v), minimum(lo, v)
            if abs(v) >= gate:                   # outside the residual gate
                use = 0.0
            n_used += use
            total += v * use
        used[k] = n_used
        # the gate widens only while two or more candidates agree (spread below the gate);
        # once a wheel is in, the widening shrinks while v_x converges to it
        if n_cand > 1.5 and hi - lo < gate - unused[k]:
            unused[k] = unused[k] + growth * dt
        if n_used > 0.5:
            unused[k] = maximum(unused[k] - 2.0 * growth * dt, 0.0)
        eps[k] = total / maximum(n_used, 1.0)


@kernel
def _corrections(vx, vy, sin_grade, sin_bank, ax_lp, stopped, stand, allstop, rr_offset,
                 eps, u_y, limit, hold, omega, phi, ax, ay, r, force_x, fresh_w, fresh_m, fresh_b,
                 fresh_ax, dt, k_v, k_grade_g, k_rate_g, grade_rate, used, k_bank_g, l_rear,
                 rest_k, drag, mass, use_start, inv_span, hold_k, bank_rate, unused, settle):
    """Additions 1-4 and the learning of addition 6 (module doc), in place, per vehicle.
    ``k_v`` and ``k_grade_g`` = k_grade / g include the start-up boost; ``k_bank_g`` =
    k_bank / g; ``rest_k`` = dt / rest_time; ``stand`` holds the last step's standstill test;
    addition 12: ``limit`` the friction use eq. (12) claims, ``inv_span`` = 1/(use_full -
    use_start), ``hold_k`` = dt/bank_hold, ``hold`` its state; addition 14: ``bank_rate``, rad/s;
    addition 15: ``unused`` the gate widening of addition 1, m/s, ``settle`` s that two or more
    wheels have been used."""
    for k in range(vx.shape[0]):
        # v_x += dt (k_v eps - g sin(grade)),   g sin(grade) -= dt k_grade eps
        vx[k] = vx[k] + (sin_grade[k] * -G + eps[k] * k_v) * dt
        # addition 15: the wheels teach the grade only above V_GRADE, outside a re-acquisition
        # (widened gate: the residual is v_x's drift, not grade) and from two or more wheels
        # used for SETTLE_TIME; otherwise the grade holds
        settle[k] = settle[k] + dt if used[k] > 1.5 else 0.0
        if abs(vx[k]) >= V_GRADE and unused[k] <= 0.0 and settle[k] >= SETTLE_TIME:
            # third pole: the grade's rate of change, used only while the wheels teach (else
            # a rate would be extrapolated into the grade and v_x for as long as they slip)
            grade_rate[k] = minimum(maximum(grade_rate[k] + eps[k] * (-dt * k_rate_g),
                                            -RATE_MAX), RATE_MAX)
            sin_grade[k] = sin_grade[k] + eps[k] * (-dt * k_grade_g) + grade_rate[k] * dt
        else:
            grade_rate[k] = 0.0
        sin_grade[k] = minimum(maximum(sin_grade[k], -0.5), 0.5)
        # addition 12: at the friction limit the lateral sliding term is taken back out of v_y
        # (eq. (16) without it: the kinematics, v_y' = a_y - g sin(phi) - r v_x - g sin(bank))
        # with the weight w of the friction use the model claims, and the bank loop waits until
        # bank_hold s after w has fallen (hold = max(w, hold - dt/bank_hold))
        w = minimum(maximum((limit[k] - use_start) * inv_span, 0.0), 1.0)
        vy[k] = vy[k] - u_y[k] * w * dt
        hold[k] = maximum(w, hold[k] - hold_k)
        if not stand[k]:                         # g sin(bank) -= dt k_bank u_y while moving
            sin_bank[k] = sin_bank[k] + u_y[k] * (1.0 - hold[k]) * (-dt * k_bank_g)
            # addition 14: d sin(bank)/dt = cos(bank) d(bank)/dt, the rate from the roll gyro
            cos_bank = math.sqrt(maximum(1.0 - sin_bank[k] * sin_bank[k], 0.0))
            sin_bank[k] = sin_bank[k] + bank_rate[k] * cos_bank * dt
        sin_bank[k] = minimum(maximum(sin_bank[k], -0.5), 0.5)
        vy[k] = vy[k] + sin_bank[k] * (-dt * G)  # v_y -= dt g sin(bank)
        # addition 7: with (almost) no lateral tire force, |a_y - g sin(phi)| < KIN_ALAT, the
        # rear slip angle is ~0 and v_y = l_R r (kinematics of notes item 6); v_y relaxes to it
        # over KIN_TIME.  Where eq. (12) has lost its slip sensitivity (spinning or locked
        # wheels) this is the only anchor left against the gyro bias times v_x
        sin_phi = math.sin(phi[k])
        ay_level = sin_phi * -G + ay[k]
        if abs(ay_level) < KIN_ALAT:
            vy[k] = vy[k] + (r[k] * l_rear - vy[k]) * (dt / KIN_TIME)
        # addition 4: standstill
        w_max = 0.0
        for i in range(4):
            w_max = maximum(w_max, abs(omega[i, k]))
        still = w_max < OMEGA_STOP
        allstop[k] = still
        if still:
            vx[k] = maximum(vx[k], 0.0)          # locked wheels do not reverse
        ax_lp[k] = ax_lp[k] + (ax[k] - ax_lp[k]) * (dt / AX_TIME)
        still = still and abs(ax_lp[k]) < A_STOP
        stopped[k] = stopped[k] + dt if still else 0.0      # time the two have held
        still = still and (abs(vx[k]) < V_STOP or stopped[k] > T_STOP)  # else: a locked slide
        stand[k] = still
        if still:
            vx[k] = 0.0
            vy[k] = 0.0
            grade_rate[k] = 0.0
            sin_grade[k] = sin_grade[k] + (ax[k] * (1.0 / G) - sin_grade[k]) * rest_k
            sin_bank[k] = sin_bank[k] + (ay[k] * (1.0 / G) - sin_phi - sin_bank[k]) * rest_k
        # addition 6: the wheel observer's F_x includes the rolling resistance (eq. (7) has
        # none), the body's specific force does not: the mean offset
        # b = LP((sum F_x_hat - m a_x - C_x v_x|v_x|)/4) (low-pass RR_TIME), learnt only from
        # fresh inputs (a held wheel speed or torque makes F_x_hat wrong for the outage, and the
        # 5 s filter would carry that error long after the inputs return)
        if not allstop[k] and fresh_w[k] and fresh_m[k] and fresh_b[k] and fresh_ax[k]:
            total = force_x[0, k] + force_x[1, k] + force_x[2, k] + force_x[3, k]
            b = (total - abs(vx[k]) * vx[k] * drag - ax[k] * mass) * 0.25
            rr_offset[k] = rr_offset[k] + (b - rr_offset[k]) * (dt / RR_TIME)


@kernel
def _bank_rate(phi_m, rate_m, bank_rate, roll_rate, ay, yaw_rate, sin_grade, sin_bank, c, k_s,
               b, dt):
    """Addition 14: the suspension's roll (eq. (13) driven by a_y alone, not by the gyro;
    ``c`` = C_roll/J_x 1/s, ``k_s`` = K_roll/J_x 1/s^2, ``b`` = m_s h_roll/J_x rad/m), by
    semi-implicit Euler (stable for this lightly damped pair at dt = 1-10 ms), and ``bank_rate``
    = the roll gyro minus the suspension's roll rate minus the turn on the grade,
    r tan(theta_r)/cos(phi_r) (the road turns about the vertical), rad/s."""
    for k in range(ay.shape[0]):
        rate_m[k] = rate_m[k] + dt * (-c * rate_m[k] - k_s * phi_m[k] + b * ay[k])
        phi_m[k] = phi_m[k] + dt * rate_m[k]
        cos_grade = math.sqrt(maximum(1.0 - sin_grade[k] * sin_grade[k], 1e-6))
        cos_bank = math.sqrt(maximum(1.0 - sin_bank[k] * sin_bank[k], 1e-6))
        turn = yaw_rate[k] * sin_grade[k] / (cos_grade * cos_bank)
        bank_rate[k] = roll_rate[k] - rate_m[k] - turn


@kernel
def _static_roll(phi_m, rate_m, ay, gain, mask):
    """The suspension model at rest under a_y (phi = m_s h_roll a_y / K_roll), where ``mask``."""
    for k in range(ay.shape[0]):
        if mask[k]:
            phi_m[k] = gain * ay[k]
            rate_m[k] = 0.0


@kernel
def _grade_rollback(sin_grade, history, used, used_prev, slot):
    """Addition 10: when the last usable wheel is lost (spin-up or lock), the grade goes back to
    its value ROLLBACK_TIME ago (``history[slot]``, (K, n)): the slip onset pulled it through
    the linear tire model before the gates closed, and v_x will now integrate it."""
    for k in range(sin_grade.shape[0]):
        if used_prev[k] > 0.5 and used[k] < 0.5:
            sin_grade[k] = history[slot, k]
        used_prev[k] = used[k]


@kernel
def _store_row(history, row, slot):
    for k in range(row.shape[0]):
        history[slot, k] = row[k]


@kernel
def _outputs(out_vx, out_vy, out_beta, out_r, out_roll, out_grade, out_bank, out_fx, out_fy,
             vx, vy, r_hat, sin_grade, sin_bank, v_min, force_x, force_y, rr_offset, fz,
             allstop, phi, ax, ay, hold, cos_d, sin_d, u_r, u_r_lp, u_r_k, mass, l_front,
             l_rear, yaw_inertia):
    """The outputs: v_x, v_y, beta (velocity.sideslip's equation), r_hat and phi as the
    observers hold them, grade and bank from their sines; F_x, F_y (4, n): addition 6
    (F_x - offset), or addition 5 at four stopped wheels (at rest, or locked in a slide), whose
    forces are held by unknown brake torques so that eq. (7) says nothing: the specific force
    shared by the eq. (6) loads, F_x,i = a_x F_z,i/g, F_y,i = (a_y - g sin(phi)) F_z,i/g
    (eq. (3)).  Addition 13 scales the F_y outputs of each axle (``hold`` addition 12's weight,
    ``u_r`` the yaw sliding term, ``u_r_lp`` its low-pass state, ``u_r_k`` = dt/U_R_TIME)."""
    for k in range(ax.shape[0]):
        out_vx[k], out_vy[k], out_r[k], out_roll[k] = vx[k], vy[k], r_hat[k], phi[k]
        out_beta[k] = beta(vx[k], vy[k], v_min)
        out_grade[k] = math.asin(sin_grade[k])
        out_bank[k] = math.asin(sin_bank[k])
        ay_level = math.sin(phi[k]) * -G + ay[k]
        # addition 13: the axles' lateral forces that the specific force and the yaw moment
        # imply, F_f + F_r = m (a_y - g sin(phi)) - sum F_x sin(d) and
        # l_F F_f - l_R F_r = M_y,hat + J_z LP(u_r), against eq. (12)'s A_f, A_r
        front, rear, side = 0.0, 0.0, 0.0
        for i in range(4):
            if i < 2:
                front += force_y[i, k] * cos_d[i, k]
            else:
                rear += force_y[i, k] * cos_d[i, k]
            side += force_x[i, k] * sin_d[i, k]
        u_r_lp[k] = u_r_lp[k] + (u_r[k] - u_r_lp[k]) * u_r_k
        weight = maximum(hold[k], minimum(abs(ay_level) * (1.0 / FY_ALAT), 1.0))
        total = ay_level * mass - side
        s_f, s_r = 1.0, 1.0
        if abs(front) > FY_MIN and abs(rear) > FY_MIN:
            new_front = (total * l_rear + front * l_front - rear * l_rear
                         + yaw_inertia * u_r_lp[k]) / (l_front + l_rear)
            s_f = minimum(maximum(new_front / front, SCALE_MIN), SCALE_MAX)
            s_r = minimum(maximum((total - new_front) / rear, SCALE_MIN), SCALE_MAX)
        elif abs(front + rear) > FY_MIN:
            s_f = minimum(maximum(total / (front + rear), SCALE_MIN), SCALE_MAX)
            s_r = s_f
        s_f = (s_f - 1.0) * weight + 1.0
        s_r = (s_r - 1.0) * weight + 1.0
        for i in range(4):
            if allstop[k]:
                out_fx[i, k] = fz[i, k] * ax[k] * (1.0 / G)
                out_fy[i, k] = fz[i, k] * ay_level * (1.0 / G)
            else:
                out_fx[i, k] = force_x[i, k] - rr_offset[k]
                out_fy[i, k] = force_y[i, k] * (s_f if i < 2 else s_r)


class Variant(paper.Chain):
    """The paper chain with the friction bound, then the corrections of the module docstring.
    Wheel-major like estimator.variants.paper: per-wheel arrays are (4, n)."""

    def __init__(self, vehicle: VehicleParams, gains: Gains, n: int, dt: float, inputs,
                 outputs) -> None:
        super().__init__(vehicle, gains.base, n, dt, inputs, outputs)
        self.g = gains
        self._inv_cs = 1.0 / self.lateral.c_sigma
        self._loads = normal_load_coefficients(vehicle)
        z4 = lambda: np.zeros((4, n))  # noqa: E731
        self._u_y = self.velocity.sliding_rows[1]
        self._vxi, self._fz = z4(), z4()
        self._limit = np.zeros(n)
        """Friction use that eq. (12) claims, the largest of the four wheels (addition 12)."""
        self._hold = np.zeros(n)
        """Addition 12's bank-loop hold, 0..1."""
        self._u_r_lp = np.zeros(n)
        """Low-passed yaw sliding term u_r, rad/s^2 (addition 13)."""
        self._phi_m, self._rate_m = np.zeros(n), np.zeros(n)
        """Addition 14: the suspension model's roll, rad, and roll rate, rad/s."""
        self._bank_rate = np.zeros(n)
        """Addition 14: the road's bank rate seen by the roll gyro, rad/s."""
        self._settle = np.full(n, SETTLE_TIME)
        """Addition 15: s that two or more wheels have been used without a break (SETTLE_TIME
        at a start: no wheel is coming back from a slip)."""
        self._all = np.ones(n, dtype=bool)
        _, k_roll, b_roll = self.roll.model
        self._static_gain = b_roll / k_roll
        """Addition 14's suspension at rest: roll per a_y, m_s h_roll / K_roll, rad s^2/m."""
        self._ax = np.zeros(n)
        """Addition 8: a_x compensated for the body pitch, m/s^2."""
        self._omega_prev, self._domega = z4(), z4()
        self.sin_grade = np.zeros(n)
        self.sin_bank = np.zeros(n)
        self.grade_rate = np.zeros(n)
        """d(sin(grade))/dt, 1/s (third grade pole; 0 with two)."""
        self._grade_history = np.zeros((max(1, int(round(ROLLBACK_TIME / dt))), n))
        """sin(grade) of the last ROLLBACK_TIME s, a ring (addition 10); row ``_slot`` is the
        oldest."""
        self._slot = 0
        self._used_prev = np.zeros(n)
        self.eps = np.zeros(n)
        """Mean slip-corrected wheel-speed residual of the used wheels, m/s (0 if none)."""
        self.used = np.zeros(n)
        """Number of wheels used as v_x measurement at the last step."""
        self.unused = np.zeros(n)
        """GATE_GROWTH times the time since a wheel was last usable, m/s."""
        self._stand = np.zeros(n, dtype=bool)
        self._allstop = np.zeros(n, dtype=bool)
        self.rr_offset = np.zeros(n)
        """Rolling-resistance offset of F_x_hat per wheel, N (addition 6)."""
        self._age = 0.0
        """s since construction or reset() (batch-wide; reset_vehicles does not restart it)."""
        self.ax_lp = np.zeros(n)
        self.stopped = np.zeros(n)
        """Time all wheels have been stopped with a small a_x, s."""

    def reset(self) -> None:
        self._reset_chain()
        self.sin_grade.fill(0.0)
        self.sin_bank.fill(0.0)
        self.grade_rate.fill(0.0)
        self._grade_history.fill(0.0)
        self._used_prev.fill(0.0)
        self.eps.fill(0.0)
        self.unused.fill(0.0)
        self.stopped.fill(0.0)
        self.ax_lp.fill(0.0)
        self.rr_offset.fill(0.0)
        self.used.fill(0.0)
        self._limit.fill(0.0)
        self._hold.fill(0.0)
        self._u_r_lp.fill(0.0)
        self._phi_m.fill(0.0)
        self._rate_m.fill(0.0)
        self._bank_rate.fill(0.0)
        self._settle.fill(SETTLE_TIME)
        self._stand.fill(False)
        self._allstop.fill(False)
        self._age = 0.0

    def reset_vehicles(self, mask: np.ndarray) -> None:
        """Restart the vehicles where ``mask`` (n,) is True (facade's rare path; allocates)."""
        self._reset_chain_vehicles(mask)
        self.sin_grade[mask] = 0.0
        self.sin_bank[mask] = 0.0
        # the additions' own states restart too: an overflowed rr_offset or wheel history
        # would otherwise keep F_x (and the gates) NaN after the facade's reset
        for state in (self.eps, self.used, self.unused, self.stopped, self.ax_lp, self.rr_offset,
                      self._limit, self._hold, self._u_r_lp, self._bank_rate):
            state[mask] = 0.0
        self._settle[mask] = SETTLE_TIME
        self._used_prev[mask] = 0.0
        self.grade_rate[mask] = 0.0
        self._grade_history[:, mask] = 0.0
        self._omega_prev[:, mask] = self._omega[:, mask]
        self._domega[:, mask] = 0.0
        _static_roll(self._phi_m, self._rate_m, self.inputs.ay, self._static_gain, mask)

    def _prime(self) -> None:
        """First step: the chain's start (paper.Chain._prime), and no wheel acceleration."""
        np.copyto(self._omega_prev, self._omega)
        self._domega.fill(0.0)
        _static_roll(self._phi_m, self._rate_m, self.inputs.ay, self._static_gain, self._all)
        super()._prime()

    def step(self) -> None:
        i, o, v, g, dt, p = self.inputs, self.outputs, self.velocity, self.g, self.dt, self.vehicle
        wheel, lat, fresh = self.wheel, self.lateral, self.input_fresh
        if not self._primed:
            self._prime()
        # the paper chain (order of estimator.variants.paper), with addition 0 after eq. (12)
        steering_cos_sin(i.steering_wheel_angle, p.steering_ratio, self._cos_d, self._sin_d)
        wheel.step(self._omega, self._motor, self._brake)
        wheel_velocities(v.vx, v.vy, i.yaw_rate, self._wheel_x, self._wheel_y, self._cos_d,
                         self._sin_d, self._vwx, self._vwy)
        slips(self._omega, self._vwx, self._vwy, p.effective_radius, g.base.v_min,
              self._sigma, self._tan_alpha, self._den)
        lat.step(wheel.force, self._sigma, self._tan_alpha, self._den)
        c0, c_ax, c_ay = self._loads
        ax = self._ax
        _pitch_compensated(i.ax, p.pitch_gradient, ax)
        _friction_bound(self._fz, lat.force, wheel.force, ax, i.ay, c0, c_ax, c_ay, g.mu_max,
                        self._limit, self._sigma, self._tan_alpha, lat.c_sigma, lat.c_alpha)
        body_forces(wheel.force, lat.force, self._cos_d, self._sin_d, self._body)
        total_forces(self._body, self._w, v.vx, self._drag, self._accel3)
        self.roll.step(i.roll_rate, i.ay)
        _bank_rate(self._phi_m, self._rate_m, self._bank_rate, i.roll_rate, i.ay, i.yaw_rate,
                   self.sin_grade, self.sin_bank, *self.roll.model, dt)
        v.step(ax, i.ay, i.yaw_rate, self.roll.phi, self._accel3)
        # additions 1-4, 6, 7 (module doc)
        _wheel_residual(self.eps, self.used, self.unused, self._vxi, self._fz, self._omega_prev,
                        self._domega, wheel.force, lat.force, self._omega, v.vx, v.vy,
                        i.yaw_rate, ax, self._cos_d, self._sin_d, self._wheel_x, self._wheel_y,
                        self._inv_cs, p.effective_radius, dt, 1.0 / g.mu_ref, g.slip_tol,
                        g.gate_ratio, g.gate_speed, g.gate_accel, GATE_GROWTH)
        _grade_rollback(self.sin_grade, self._grade_history, self.used, self._used_prev,
                        self._slot)
        boost = BOOST if self._age < BOOST_TIME else 1.0
        self._age += dt
        _corrections(v.vx, v.vy, self.sin_grade, self.sin_bank, self.ax_lp, self.stopped,
                     self._stand, self._allstop, self.rr_offset, self.eps, self._u_y,
                     self._limit, self._hold, self._omega, self.roll.phi, ax, i.ay,
                     i.yaw_rate, wheel.force, fresh.wheel_speed, fresh.motor_torque,
                     fresh.brake_pressure, fresh.ax,
                     dt, g.k_v * boost, g.k_grade * boost * boost / G, g.k_rate / G,
                     self.grade_rate, self.used, g.k_bank / G, p.l_rear,
                     dt / g.rest_time, p.drag_coefficient, p.mass, g.use_start,
                     1.0 / (g.use_full - g.use_start), dt / g.bank_hold, self._bank_rate,
                     self.unused, self._settle)
        _store_row(self._grade_history, self.sin_grade, self._slot)
        self._slot = (self._slot + 1) % self._grade_history.shape[0]
        _outputs(o.vx, o.vy, o.beta, o.yaw_rate, o.roll, o.grade, o.bank, self._out_fx,
                 self._out_fy, v.vx, v.vy, v.r_hat, self.sin_grade, self.sin_bank, g.base.v_min,
                 wheel.force, lat.force, self.rr_offset, self._fz, self._allstop,
                 self.roll.phi, ax, i.ay, self._hold, self._cos_d, self._sin_d,
                 v.sliding_rows[2], self._u_r_lp, dt / (U_R_TIME + dt), p.mass, p.l_front,
                 p.l_rear, p.yaw_inertia)
